"""Cubic pieces in Bernstein form: the exact way to bound a polynomial.

A cubic on [a, b] written in the Bernstein basis of degree 3 lies in the
convex hull of its four control points, and a linear function of it is
non-negative on [a, b] whenever it is at its four control points. So a
linear constraint on a trajectory over a whole interval becomes four linear
inequalities on those points, with nothing sampled and nothing missed.

Every conversion here is a linear map, written as a small matrix, and all
products use ``numpy.einsum`` (numpy's own loops, never BLAS), so that the
numbers are the same whichever BLAS kernel the machine picks.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for 2-D a and 1- or 2-D b, computed without BLAS."""
    return np.einsum("ij,j...->i...", a, b)


@lru_cache(maxsize=4096)
def _shift(delta: float) -> np.ndarray:
    """Power coefficients in tau, re-expressed in tau' = tau - delta (4x4)."""
    d = delta
    m = np.array([[1.0, d, d * d, d ** 3],
                  [0.0, 1.0, 2 * d, 3 * d * d],
                  [0.0, 0.0, 1.0, 3 * d],
                  [0.0, 0.0, 0.0, 1.0]])
    m.setflags(write=False)
    return m


@lru_cache(maxsize=4096)
def _to_bernstein(dt: float) -> np.ndarray:
    """Power coefficients on an interval of length dt -> its 4 Bernstein points."""
    m = np.array([[1.0, 0.0, 0.0, 0.0],
                  [1.0, dt / 3, 0.0, 0.0],
                  [1.0, 2 * dt / 3, dt * dt / 3, 0.0],
                  [1.0, dt, dt * dt, dt ** 3]])
    m.setflags(write=False)
    return m


def piece_map(delta: float, dt: float) -> np.ndarray:
    """The 4x4 map from a segment's power coefficients (in time since the
    segment's start) to the Bernstein points of its piece that starts delta
    after the segment's start and lasts dt (read-only: it is cached)."""
    return _piece_map(float(delta), float(dt))


@lru_cache(maxsize=8192)
def _piece_map(delta: float, dt: float) -> np.ndarray:
    m = mul(_to_bernstein(dt), _shift(delta))
    m.setflags(write=False)
    return m


def piece_maps(delta: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """``piece_map`` for arrays of pieces at once: (P, 4, 4). Each entry is
    the sum ``_to_bernstein(dt) @ _shift(delta)`` makes, its terms added in
    the same order (the zero terms left out), so with the same bits."""
    d = np.asarray(delta, float)
    t = np.asarray(dt, float)
    d2, d3, d2_3, d_2, d_3 = d * d, d ** 3, 3 * d * d, 2 * d, 3 * d
    t_3, t2_3, tt_3, tt = t / 3, 2 * t / 3, t * t / 3, t * t
    out = np.empty((len(d), 4, 4))
    out[:, :, 0] = 1.0
    out[:, 0, 1], out[:, 0, 2], out[:, 0, 3] = d, d2, d3
    out[:, 1, 1] = d + t_3
    out[:, 1, 2] = d2 + t_3 * d_2
    out[:, 1, 3] = d3 + t_3 * d2_3
    out[:, 2, 1] = d + t2_3
    out[:, 2, 2] = d2 + t2_3 * d_2 + tt_3
    out[:, 2, 3] = d3 + t2_3 * d2_3 + tt_3 * d_3
    out[:, 3, 1] = d + t
    out[:, 3, 2] = d2 + t * d_2 + tt
    out[:, 3, 3] = d3 + t * d2_3 + tt * d_3 + t ** 3
    return out


def bernstein(coefs: np.ndarray, delta: float, dt: float) -> np.ndarray:
    """Bernstein points (4, ...) of a segment's piece (see ``piece_map``)."""
    return mul(piece_map(delta, dt), coefs)


def closest_to_origin(points: np.ndarray) -> np.ndarray:
    """The point of the convex hull of ``points`` (K, 2) nearest the origin
    (the origin itself when it lies inside)."""
    p = np.asarray(points, dtype=float)
    k = len(p)
    if k == 1:
        return p[0].copy()
    # inside a triangle of three of the points?
    for i in range(k):
        for j in range(i + 1, k):
            for m in range(j + 1, k):
                a, b, c = p[i], p[j], p[m]
                d1 = a[0] * b[1] - a[1] * b[0]
                d2 = b[0] * c[1] - b[1] * c[0]
                d3 = c[0] * a[1] - c[1] * a[0]
                if (d1 >= 0 and d2 >= 0 and d3 >= 0) or (d1 <= 0 and d2 <= 0 and d3 <= 0):
                    if abs(d1) + abs(d2) + abs(d3) > 0:
                        return np.zeros(2)
    best, best_d = p[0], float(p[0][0] ** 2 + p[0][1] ** 2)
    for i in range(k):
        for j in range(i + 1, k):
            a, e = p[i], p[j] - p[i]
            ee = float(e[0] * e[0] + e[1] * e[1])
            s = 0.0 if ee == 0.0 else min(1.0, max(0.0, -float(a[0] * e[0] + a[1] * e[1]) / ee))
            q = a + s * e
            d = float(q[0] * q[0] + q[1] * q[1])
            if d < best_d:
                best, best_d = q, d
    return np.array(best, dtype=float)


_TRIPLES = np.array([(i, j, m) for i in range(4) for j in range(i + 1, 4) for m in range(j + 1, 4)])
_PAIRS = np.array([(i, j) for i in range(4) for j in range(i + 1, 4)])


def closest_many(points: np.ndarray) -> np.ndarray:
    """``closest_to_origin`` of each set of four points (P, 4, 2) at once,
    by the same arithmetic, so with the same bits: (P, 2)."""
    p = np.asarray(points, dtype=float)
    a, b, c = (p[:, _TRIPLES[:, k]] for k in range(3))  # (P, 4 triangles, 2)
    d1 = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    d2 = b[..., 0] * c[..., 1] - b[..., 1] * c[..., 0]
    d3 = c[..., 0] * a[..., 1] - c[..., 1] * a[..., 0]
    same = (((d1 >= 0) & (d2 >= 0) & (d3 >= 0)) | ((d1 <= 0) & (d2 <= 0) & (d3 <= 0)))
    inside = (same & (np.abs(d1) + np.abs(d2) + np.abs(d3) > 0)).any(axis=1)
    s0, e = p[:, _PAIRS[:, 0]], p[:, _PAIRS[:, 1]] - p[:, _PAIRS[:, 0]]  # (P, 6, 2)
    ee = e[..., 0] * e[..., 0] + e[..., 1] * e[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.minimum(1.0, np.maximum(0.0, -(s0[..., 0] * e[..., 0] + s0[..., 1] * e[..., 1]) / ee))
    s = np.where(ee == 0.0, 0.0, s)
    q = np.concatenate([p[:, :1], s0 + s[..., None] * e], axis=1)  # the first point, then edges
    d = q[..., 0] * q[..., 0] + q[..., 1] * q[..., 1]
    best = q[np.arange(len(p)), np.argmin(d, axis=1)]
    best[inside] = 0.0
    return best


def polygon_normals(sides: int) -> np.ndarray:
    """Unit outward normals of a regular polygon with ``sides`` sides. The
    polygon {x : n_i . x <= r cos(pi / sides)} lies inside the disc of radius
    r, touching it at its corners."""
    angles = 2 * np.pi * (np.arange(sides) + 0.5) / sides
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)
