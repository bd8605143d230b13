"""The one definition of "in radio range" (paper eq. 5), shared by the radio
and the metrics so that both always agree, down to the last bit."""

from __future__ import annotations

import numpy as np


def squared_distances(points: np.ndarray, i: int) -> np.ndarray:
    """|p_j - p_i|^2 for every j, as one vectorised computation."""
    d = points - points[i]
    return d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]


def squared_distances_xy(x: np.ndarray, y: np.ndarray, i: int) -> np.ndarray:
    """The same as ``squared_distances``, from separate coordinate arrays
    (contiguous, so faster); bit for bit the same numbers."""
    dx = x - x[i]
    dx *= dx
    dy = y - y[i]
    dy *= dy
    dx += dy
    return dx


def in_range(d2: np.ndarray, range_a, range_b) -> np.ndarray:
    """Links whose squared length d2 is within min(Rbar_a, Rbar_b)."""
    lim = np.minimum(range_a, range_b)
    return d2 <= lim * lim
