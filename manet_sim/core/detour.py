"""A way round robots at rest: the shortest path from a robot to its goal
that keeps clear of discs (``planner.detour``).

A robot whose straight way to its goal runs into robots that have arrived
and rest can wedge itself between them, where the gap is too narrow for it,
and stay there: its cost pulls it straight on, and the separating lines
hold it. The path here goes round them instead. It is a guide for the cost
only (``core.safe_round._aim``): the constraints, and so the safety
argument, do not change.

The discs are the resting robots, grown by the robot's own radius and a
gap. Each is replaced by the regular polygon of ``CORNERS`` corners drawn
round it; the path runs between the start, the goal and those corners along
segments that cut no disc (a visibility graph), shortest first (Dijkstra),
with a few more points from which to leave the discs that hold the start.
A disc that holds the start (a robot already near the one at rest) is
shrunk to leave the start just outside, so that the path may leave it but
comes no nearer its centre; one that holds the goal is shrunk to the bare
disc (the radius sum, no gap), or to leave the goal just outside if that
still holds it. A robot squeezed between two robots at rest then finds the
way out that the gap leaves it: ahead only where it has passed the gap's
narrowest point, and there the separating lines let it on; short of it,
they hold it as firmly as the discs (a gap a few mm wider than the robot is
one it does not get through), and the way goes back out.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

CORNERS = 16       # corners of the polygon drawn round each disc
INSIDE = 1e-6      # m: a disc that holds the start or the goal leaves it this far outside
ESCAPE = 0.25      # m: how far the way-out points lie from the start (below)


def way_round(start: np.ndarray, goal: np.ndarray, centres: np.ndarray,
              radii: np.ndarray, inner: np.ndarray | None = None) -> np.ndarray | None:
    """The shortest way from ``start`` to ``goal`` that cuts none of the
    discs (``centres`` (K, 2), ``radii`` (K,)), as its points from start to
    goal (P, 2): just the two when the straight way is clear, else with
    corners of the polygons round the discs between; None when no way
    exists. A disc that holds the start is shrunk to leave it just
    outside; one that holds the goal to ``inner`` (K,; default ``radii``),
    or less if that still holds it."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    ends = np.array([start, goal])
    if not np.size(radii):
        return ends
    centres, radii, holds = _discs(start, goal, centres, radii, inner)
    # ways out of the discs that hold the start: straight away from each
    # centre, and along its tangents; where two hold it from either side
    # (a robot squeezed between two), only a tangent may be clear
    away = start - holds
    away /= np.maximum(np.hypot(*away.T), 1e-12)[:, None]
    tangent = np.stack([-away[:, 1], away[:, 0]], axis=1)
    exits = start + ESCAPE * np.vstack([away, tangent, -tangent])
    if _clear(ends[:1], ends[1:], centres, radii)[0, 0]:
        return ends
    angle = 2 * np.pi * np.arange(CORNERS) / CORNERS
    ring = np.stack([np.cos(angle), np.sin(angle)], axis=1) / np.cos(np.pi / CORNERS)
    corners = (centres[:, None, :] + radii[:, None, None] * ring[None]).reshape(-1, 2)
    # a corner inside another disc is no way through
    gap = np.hypot(corners[:, None, 0] - centres[None, :, 0],
                   corners[:, None, 1] - centres[None, :, 1])
    corners = corners[(gap >= radii[None, :] - 1e-9).all(axis=1)]
    nodes = np.vstack([ends, exits, corners])
    ok = _clear(nodes, nodes, centres, radii)
    length = np.hypot(nodes[:, None, 0] - nodes[None, :, 0], nodes[:, None, 1] - nodes[None, :, 1])
    weights = np.where(ok, length, 0.0)
    np.fill_diagonal(weights, 0.0)
    dist, before = dijkstra(csr_matrix(weights), directed=False, indices=0,
                            return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    way = [1]
    while way[-1] != 0:
        way.append(before[way[-1]])
    return nodes[way[::-1]]


def _discs(start: np.ndarray, goal: np.ndarray, centres, radii, inner):
    """The discs a way keeps clear of (``way_round``): those that hold the
    start or the goal shrunk, those shrunk to nothing left out; and the
    centres of the discs that held the start, (H, 2)."""
    centres = np.asarray(centres, float).reshape(-1, 2)
    radii = np.asarray(radii, float).reshape(-1)
    inner = radii if inner is None else np.minimum(np.asarray(inner, float).reshape(-1), radii)
    off = np.hypot(*(start - centres).T)
    holds = off < radii
    # the way comes no nearer such a disc's centre than the start (module docstring)
    radii = np.where(holds, off - INSIDE, radii)
    off = np.hypot(*(goal - centres).T)
    radii = np.where(off < radii, np.minimum(inner, off - INSIDE), radii)
    live = radii > 0
    return centres[live], radii[live], centres[holds]


def in_sight(way: np.ndarray, distance: float, centres: np.ndarray, radii: np.ndarray,
             inner: np.ndarray | None = None, step: float = 0.05) -> np.ndarray:
    """The point furthest along ``way`` (a ``way_round`` answer, for the
    same discs), at most ``distance`` on, that the straight line from the
    way's start reaches without cutting a disc. A robot that aims there
    follows the way round a bend, where the point ``distance`` on (``along``)
    may lie behind the disc the bend goes round. The way's first corner is
    always in sight; the points tried lie ``step`` apart, and at corners."""
    start = way[0]
    centres, radii, _ = _discs(start, way[-1], centres, radii, inner)
    marks = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(way, axis=0).T))])
    end = min(distance, marks[-1])
    tries = np.union1d(np.append(np.arange(step, end, step), end), marks[(marks > 0) & (marks < end)])
    points = np.array([along(way, d) for d in tries])
    # the first leg is clear by construction: rounding must not lose it
    seen = _clear(way[:1], points, centres, radii)[0] | (tries <= marks[1])
    return points[int(np.flatnonzero(seen).max())]


def along(way: np.ndarray, distance: float) -> np.ndarray:
    """The point ``distance`` along ``way`` (its end, if it is shorter)."""
    legs = np.hypot(*np.diff(way, axis=0).T)
    for k, leg in enumerate(legs):
        if distance <= leg and leg > 0:
            return way[k] + (way[k + 1] - way[k]) * (distance / leg)
        distance -= leg
    return way[-1]


def _clear(a: np.ndarray, b: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(len(a), len(b)): the segment from a[i] to b[j] comes no nearer any
    centre than its radius."""
    d = b[None, :, :] - a[:, None, :]                                   # (A, B, 2)
    rel = centres[None, None, :, :] - a[:, None, None, :]               # (A, 1, K, 2)
    dd = d[..., 0] ** 2 + d[..., 1] ** 2                                # (A, B)
    along = (rel[..., 0] * d[..., None, 0] + rel[..., 1] * d[..., None, 1]) \
        / np.where(dd > 0, dd, 1.0)[..., None]                          # (A, B, K)
    along = np.clip(along, 0.0, 1.0)
    px = rel[..., 0] - along * d[..., None, 0]
    py = rel[..., 1] - along * d[..., None, 1]
    return (np.hypot(px, py) >= radii - 1e-9).all(axis=2)
