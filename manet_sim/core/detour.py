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
A disc that holds the start (a robot already near the one at rest) or the
goal is shrunk to the bare disc (the radius sum, no gap), or to leave it
just outside if that still holds it, so the path may leave it but not cross
it; a robot squeezed between two robots at rest then finds the way out
that the gap leaves it.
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
    exists. A disc that holds the start or the goal is shrunk to
    ``inner`` (K,; default ``radii``), or less if that still holds it."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    centres = np.asarray(centres, float).reshape(-1, 2)
    radii = np.asarray(radii, float).reshape(-1)
    inner = radii if inner is None else np.minimum(np.asarray(inner, float).reshape(-1), radii)
    ends = np.array([start, goal])
    if not len(radii):
        return ends
    holds = np.hypot(*(start - centres).T) < radii
    for end in ends:
        off = np.hypot(*(end - centres).T)
        radii = np.where(off < radii, np.minimum(inner, off - INSIDE), radii)
    # ways out of the discs that hold the start: straight away from each
    # centre, and along its tangents; where two hold it from either side
    # (a robot squeezed between two), only a tangent may be clear
    away = start - centres[holds]
    away /= np.maximum(np.hypot(*away.T), 1e-12)[:, None]
    tangent = np.stack([-away[:, 1], away[:, 0]], axis=1)
    exits = start + ESCAPE * np.vstack([away, tangent, -tangent])
    live = radii > 0
    centres, radii = centres[live], radii[live]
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
