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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .model import MAX_ROBOTS, key, positive


def _family(x: str) -> str | None:
    return None if x in FAMILIES else f"expected one of {', '.join(FAMILIES)}"


def _team_size(x: int) -> str | None:
    return None if 1 <= x <= MAX_ROBOTS else f"expected 1 to {MAX_ROBOTS} robots"


@dataclass(frozen=True)
class Layout:
    generate: str = key("crossing-columns | circle-swap | grid-shift", required=True,
                        check=_family)
    count: int = key(f"number of robots, 1 to {MAX_ROBOTS}", required=True, check=_team_size)
    spacing: float = key("m; distance between neighbours in the start formation", 1.5,
                         check=positive)
    length: float = key("m; how far the team travels in x (crossing-columns, grid-shift)",
                        10.0, check=positive)


Positions = list[tuple[float, float]]


def _crossing_columns(n: int, spacing: float, length: float) -> tuple[Positions, Positions]:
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


def _circle_swap(n: int, spacing: float, length: float) -> tuple[Positions, Positions]:
    if n == 1:
        return [(0.0, 0.0)], [(spacing, 0.0)]
    radius = max(spacing / (2 * math.sin(math.pi / n)), spacing / 2)
    angles = [2 * math.pi * i / n for i in range(n)]
    starts = [(radius * math.cos(a), radius * math.sin(a)) for a in angles]
    return starts, [(-x, -y) for x, y in starts]


def _grid_shift(n: int, spacing: float, length: float) -> tuple[Positions, Positions]:
    cols = math.ceil(math.sqrt(n))
    starts = [((i % cols) * spacing, (i // cols) * spacing) for i in range(n)]
    return starts, [(x + length, y) for x, y in starts]


FAMILIES = {
    "crossing-columns": _crossing_columns,
    "circle-swap": _circle_swap,
    "grid-shift": _grid_shift,
}


def generate(layout: Layout) -> tuple[Positions, Positions]:
    """Start and goal positions of robots 1..count, rounded to the micrometre
    so that a generated file reads back identically."""
    starts, goals = FAMILIES[layout.generate](layout.count, layout.spacing, layout.length)

    def r(ps):
        return [(round(x, 6) + 0.0, round(y, 6) + 0.0) for x, y in ps]
    return r(starts), r(goals)
