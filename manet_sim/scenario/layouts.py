"""Generated team layouts: ``robots: {generate: FAMILY, count: N, ...}``.

Each family turns a few numbers into start and goal positions, so team size
can be swept like any other key. Robots get ids 1..count in the order
listed here; every family keeps the start formation connected when
``spacing`` is below the radio range, so robot 1 (or any other) can lead.

- ``crossing-columns``: a column at x = 0, ``spacing`` apart and centred on
  y = 0, goes to a column at x = ``length``; in every block of four, from the
  bottom, robots a, b, c, d take the places of c, d, a, b, so each pair
  crosses the other (the pattern of ``scenarios/paper-16-robots.yaml``). A
  last block of two or three robots swaps its halves.
- ``circle-swap``: robots on a circle, ``spacing`` apart along it (the radius
  grows with the team), each going to the opposite point; all paths meet in
  the middle.
- ``grid-shift``: a near-square grid of ``spacing`` that moves ``length`` in
  x as one formation.
- ``grid-flip``: the grid of ``grid-shift`` moves ``length`` in x while the
  formation turns half a turn about its centre c (the middle of its
  bounding box): the robot at offset (dx, dy) from c goes to
  c + (length, 0) - (dx, dy), so every path passes through one point,
  c + (length / 2, 0).
- ``head-on``: two single files on the x axis facing each other, robots
  ``spacing`` apart at x = -(k + 1/2) ``spacing`` and x = +(k + 1/2)
  ``spacing``; each robot goes to the start of its mirror image in the other
  file, so every path meets every oncoming one on the same line. ``length``
  is not used: files ``length`` apart would start disconnected whenever it
  exceeds the radio range. With an odd count the first file has the extra
  robot, which goes to its mirror point behind the other file.
- ``random-swap``: starts drawn uniformly in a square of side ``spacing`` x
  ceil(sqrt(count)) x 1.5, at least ``spacing`` apart (rejection sampling on
  a numpy Generator seeded from ``seed``); each robot goes to another robot's
  start (a random permutation with no fixed point), so goals are as far apart
  as starts. A draw whose start formation is not connected at the default
  radio range (``comm_range``, 3 m) is redrawn, up to 20 times; after that
  the starts are grown instead, each new one drawn in the square within that
  range of one already placed, so the formation is connected whenever
  ``spacing`` is below it. A lone robot goes ``spacing`` in x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .model import MAX_ROBOTS, RobotParams, key, non_negative, positive


def _family(x: str) -> str | None:
    return None if x in FAMILIES else f"expected one of {', '.join(FAMILIES)}"


def _team_size(x: int) -> str | None:
    return None if 1 <= x <= MAX_ROBOTS else f"expected 1 to {MAX_ROBOTS} robots"


@dataclass(frozen=True)
class Layout:
    generate: str = key("crossing-columns | circle-swap | grid-shift | grid-flip | head-on | "
                        "random-swap", required=True, check=_family)
    count: int = key(f"number of robots, 1 to {MAX_ROBOTS}", required=True, check=_team_size)
    spacing: float = key("m; distance between neighbours in the start formation", 1.5,
                         check=positive)
    length: float = key("m; how far the team travels in x (crossing-columns, grid-shift, "
                        "grid-flip)", 10.0, check=positive)
    seed: int = key("seed of the random draw (random-swap)", 0, check=non_negative)


Positions = list[tuple[float, float]]


def _crossing_columns(n: int, spacing: float, length: float,
                      seed: int) -> tuple[Positions, Positions]:
    ys = [(i - (n - 1) / 2) * spacing for i in range(n)]
    goals = list(ys)
    for b in range(0, n, 4):
        block = list(range(b, min(b + 4, n)))
        half = len(block) // 2
        if half:
            order = block[half:] + block[:half] if len(block) < 4 else [b + 2, b + 3, b, b + 1]
            for i, j in zip(block, order):
                goals[i] = ys[j]
    return [(0.0, y) for y in ys], [(length, y) for y in goals]


def _circle_swap(n: int, spacing: float, length: float, seed: int) -> tuple[Positions, Positions]:
    if n == 1:
        return [(0.0, 0.0)], [(spacing, 0.0)]
    radius = max(spacing / (2 * math.sin(math.pi / n)), spacing / 2)
    angles = [2 * math.pi * i / n for i in range(n)]
    starts = [(radius * math.cos(a), radius * math.sin(a)) for a in angles]
    return starts, [(-x, -y) for x, y in starts]


def _grid(n: int, spacing: float) -> Positions:
    cols = math.ceil(math.sqrt(n))
    return [((i % cols) * spacing, (i // cols) * spacing) for i in range(n)]


def _grid_shift(n: int, spacing: float, length: float, seed: int) -> tuple[Positions, Positions]:
    starts = _grid(n, spacing)
    return starts, [(x + length, y) for x, y in starts]


def _grid_flip(n: int, spacing: float, length: float, seed: int) -> tuple[Positions, Positions]:
    starts = _grid(n, spacing)
    xs, ys = zip(*starts)
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    return starts, [(2 * cx + length - x, 2 * cy - y) for x, y in starts]


def _head_on(n: int, spacing: float, length: float, seed: int) -> tuple[Positions, Positions]:
    first = [-(k + 0.5) * spacing for k in range((n + 1) // 2)]
    xs = first + [(k + 0.5) * spacing for k in range(n // 2)]
    return [(x, 0.0) for x in xs], [(-x, 0.0) for x in xs]


RANDOM_DRAWS = 20  # uniform draws of random-swap before its starts are grown
SLACK = 2e-6  # m; kept on both bounds so that rounding to the micrometre keeps them


def _random_swap(n: int, spacing: float, length: float, seed: int) -> tuple[Positions, Positions]:
    rng = np.random.default_rng(seed)
    side = spacing * math.ceil(math.sqrt(n)) * 1.5
    reach = RobotParams().comm_range - SLACK
    if n == 1:
        (start,) = _scatter(rng, 1, side, spacing, None)
        return [start], [(start[0] + spacing, start[1])]
    for _ in range(RANDOM_DRAWS):
        starts = _scatter(rng, n, side, spacing, None)
        if connected(starts, reach):
            break
    else:
        starts = _scatter(rng, n, side, spacing, reach if spacing < reach else None)
    order = rng.permutation(n)
    while np.any(order == np.arange(n)):
        order = rng.permutation(n)
    return starts, [starts[j] for j in order]


def _scatter(rng: np.random.Generator, n: int, side: float, spacing: float,
             reach: float | None) -> Positions:
    """n points drawn uniformly in [0, side]^2, each at least ``spacing`` from
    those before it and, when ``reach`` is given, closer than it to one of
    them. A grid of cells at least ``spacing`` wide keeps each test local."""
    cell = spacing if reach is None else max(spacing, reach / 3)
    near = 1 if reach is None else math.ceil(reach / cell)
    cells: dict[tuple[int, int], list[tuple[float, float]]] = {}
    placed: Positions = []
    budget = 1000 * n + 1_000_000
    while len(placed) < n:
        for x, y in rng.uniform(0.0, side, size=(256, 2)).tolist():
            budget -= 1
            if budget < 0:
                raise ValueError(f"cannot place {n} robots {spacing:g} m apart in a "
                                 f"square of {side:g} m")
            if _fits(cells, cell, near, x, y, spacing, reach, first=not placed):
                placed.append((x, y))
                cells.setdefault((int(x // cell), int(y // cell)), []).append((x, y))
                if len(placed) == n:
                    break
    return placed


def _fits(cells, cell: float, near: int, x: float, y: float, spacing: float,
          reach: float | None, first: bool) -> bool:
    cx, cy = int(x // cell), int(y // cell)
    linked = reach is None or first
    for i in range(cx - near, cx + near + 1):
        for j in range(cy - near, cy + near + 1):
            for px, py in cells.get((i, j), ()):
                d = math.hypot(px - x, py - y)
                if d < spacing + SLACK:
                    return False
                linked = linked or d < reach
    return linked


def connected(points: Positions, reach: float) -> bool:
    """Is the unit-disk graph of ``points`` at ``reach`` connected?"""
    n = len(points)
    pairs = cKDTree(points).query_pairs(reach, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[0] == 1


FAMILIES = {
    "crossing-columns": _crossing_columns,
    "circle-swap": _circle_swap,
    "grid-shift": _grid_shift,
    "grid-flip": _grid_flip,
    "head-on": _head_on,
    "random-swap": _random_swap,
}


def generate(layout: Layout) -> tuple[Positions, Positions]:
    """Start and goal positions of robots 1..count, rounded to the micrometre
    so that a generated file reads back identically."""
    starts, goals = FAMILIES[layout.generate](layout.count, layout.spacing, layout.length,
                                              layout.seed)

    def r(ps):
        return [(round(x, 6) + 0.0, round(y, 6) + 0.0) for x, y in ps]
    return r(starts), r(goals)
