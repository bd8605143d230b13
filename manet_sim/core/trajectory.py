"""Piecewise-cubic 2-D trajectories: the one representation of motion.

The direct mover, the B-spline planner and the world all speak it. A
trajectory is a list of breakpoints ``t_0 < t_1 < ... < t_M`` and, for each
segment, four coefficient vectors ``c_k`` with
``p(t) = sum_k c_k (t - t_i)^k`` on ``[t_i, t_{i+1})``. After the last
breakpoint the robot holds its final position at rest, and before the first
one it holds its initial position at rest (so a mission's trajectories can be
installed before the mission starts).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class Trajectory:
    breaks: np.ndarray  # (M+1,) strictly increasing
    coefs: np.ndarray   # (M, 4, 2): p = c0 + c1 tau + c2 tau^2 + c3 tau^3

    def __post_init__(self):
        b = np.asarray(self.breaks, dtype=float)
        c = np.asarray(self.coefs, dtype=float)
        if b.ndim != 1 or len(b) < 2:
            raise ValueError("breaks must be a 1-D array of at least two times")
        if not np.all(np.diff(b) > 0):
            raise ValueError("breaks must be strictly increasing")
        if c.shape != (len(b) - 1, 4, 2):
            raise ValueError(f"coefs must have shape ({len(b) - 1}, 4, 2), got {c.shape}")
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coefs", c)

    @classmethod
    def built(cls, breaks: np.ndarray, coefs: np.ndarray) -> "Trajectory":
        """A trajectory from float arrays its maker already knows are well
        formed (increasing breaks, coefs of shape (M, 4, 2)): no checks."""
        traj = object.__new__(cls)
        object.__setattr__(traj, "breaks", breaks)
        object.__setattr__(traj, "coefs", coefs)
        return traj

    @property
    def t_start(self) -> float:
        return float(self.breaks[0])

    @property
    def t_end(self) -> float:
        return float(self.breaks[-1])

    @cached_property
    def end_position(self) -> np.ndarray:
        """Where the trajectory leaves the robot (read-only; ``end_state``'s
        position, computed once)."""
        p = self.state(self.t_end)[0]
        p.setflags(write=False)
        return p

    def end_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where the trajectory leaves the robot: at rest at its last point."""
        return self.state(self.t_end)

    def end_state_moving(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The state the last segment reaches at the last breakpoint, before
        the resting hold takes over (velocity and acceleration included)."""
        return self._eval(len(self.coefs) - 1, self.breaks[-1])

    def segment(self, t: float) -> tuple[float, float, np.ndarray]:
        """The segment in force at time t: (start, end, coefs (4, 2)).

        Before the first breakpoint a resting segment up to it is returned;
        from the last breakpoint on, a resting segment to infinity.
        """
        if t < self.breaks[0]:
            rest = np.zeros((4, 2))
            rest[0] = self.coefs[0, 0]
            return float(t), float(self.breaks[0]), rest
        if t >= self.breaks[-1]:
            p, _, _ = self._eval(len(self.coefs) - 1, self.breaks[-1])
            rest = np.zeros((4, 2))
            rest[0] = p
            return float(self.breaks[-1]), np.inf, rest
        i = max(int(self.breaks.searchsorted(t, side="right")) - 1, 0)
        return float(self.breaks[i]), float(self.breaks[i + 1]), self.coefs[i]

    def _eval(self, i: int, t: float):
        # on Python floats: the same operations in the same order as on the
        # arrays (so the same bits), without numpy's cost per tiny array
        (c0x, c0y), (c1x, c1y), (c2x, c2y), (c3x, c3y) = self.coefs[i].tolist()
        tau = float(t) - float(self.breaks[i])
        p = np.array([c0x + tau * (c1x + tau * (c2x + tau * c3x)),
                      c0y + tau * (c1y + tau * (c2y + tau * c3y))])
        v = np.array([c1x + tau * (2 * c2x + 3 * tau * c3x), c1y + tau * (2 * c2y + 3 * tau * c3y)])
        a = np.array([2 * c2x + 6 * tau * c3x, 2 * c2y + 6 * tau * c3y])
        return p, v, a

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time t."""
        if t < self.breaks[0]:
            return self.coefs[0, 0].copy(), np.zeros(2), np.zeros(2)
        if t >= self.breaks[-1]:
            p, _, _ = self._eval(len(self.coefs) - 1, self.breaks[-1])
            return p, np.zeros(2), np.zeros(2)
        i = max(int(self.breaks.searchsorted(t, side="right")) - 1, 0)
        return self._eval(i, t)

    def position(self, t: float) -> tuple[float, float]:
        """``state(t)``'s position as two floats (the same bits), without
        the arrays."""
        breaks = self.breaks
        if t < breaks[0]:
            x, y = self.coefs[0, 0].tolist()
            return x, y
        last = len(self.coefs) - 1
        i = last if t >= breaks[-1] else max(int(breaks.searchsorted(t, side="right")) - 1, 0)
        (c0x, c0y), (c1x, c1y), (c2x, c2y), (c3x, c3y) = self.coefs[i].tolist()
        tau = float(breaks[-1] if t >= breaks[-1] else t) - float(breaks[i])
        return (c0x + tau * (c1x + tau * (c2x + tau * c3x)),
                c0y + tau * (c1y + tau * (c2y + tau * c3y)))

    def sample(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised state at every time in ``ts``: three (K, 2) arrays."""
        ts, c, tt = self._pieces(ts)
        a = 2 * c[:, 2] + 6 * tt * c[:, 3]
        a[self._outside(ts)] = 0.0
        return self._positions(ts, c, tt), self._velocities(ts, c, tt), a

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """``sample(ts)``'s positions alone (the same bits): (K, 2)."""
        return self._positions(*self._pieces(ts))

    def velocities(self, ts: np.ndarray) -> np.ndarray:
        """``sample(ts)``'s velocities alone (the same bits): (K, 2)."""
        return self._velocities(*self._pieces(ts))

    def _pieces(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The times, the coefficients of the piece in force at each (K, 4, 2)
        and the time into it (K, 1)."""
        ts = np.asarray(ts, dtype=float)
        i = np.minimum(np.maximum(self.breaks.searchsorted(ts, side="right") - 1, 0),
                       len(self.coefs) - 1)
        tau = np.minimum(ts, self.breaks[-1]) - self.breaks[i]
        return ts, self.coefs[i], tau[:, None]

    def _positions(self, ts: np.ndarray, c: np.ndarray, tt: np.ndarray) -> np.ndarray:
        p = c[:, 0] + tt * (c[:, 1] + tt * (c[:, 2] + tt * c[:, 3]))
        p[ts < self.breaks[0]] = self.coefs[0, 0]
        return p

    def _velocities(self, ts: np.ndarray, c: np.ndarray, tt: np.ndarray) -> np.ndarray:
        v = c[:, 1] + tt * (2 * c[:, 2] + 3 * tt * c[:, 3])
        v[self._outside(ts)] = 0.0
        return v

    def _outside(self, ts: np.ndarray) -> np.ndarray:
        """Times before the start or from the end on, where the robot rests."""
        return (ts < self.breaks[0]) | (ts >= self.breaks[-1])


def resting(position, t0: float = 0.0) -> Trajectory:
    """A robot standing still at ``position`` from t0 on."""
    c = np.zeros((1, 4, 2))
    c[0, 0] = position
    return Trajectory(np.array([t0, t0 + 1.0]), c)


def then(first: Trajectory, second: Trajectory) -> Trajectory:
    """``first``, then ``second`` from its start on; a rest fills any gap.

    ``second`` must start where and when (or after) ``first`` ends at rest.
    """
    if second.t_start < first.t_end - 1e-12:
        raise ValueError("the second trajectory starts before the first ends")
    parts_b = [first.breaks]
    parts_c = [first.coefs]
    if second.t_start > first.t_end + 1e-12:
        gap = np.zeros((1, 4, 2))
        gap[0, 0] = first.end_state()[0]
        parts_b.append(np.array([second.t_start]))
        parts_c.append(gap)
    parts_b.append(second.breaks[1:])
    parts_c.append(second.coefs)
    return Trajectory(np.concatenate(parts_b), np.concatenate(parts_c))
