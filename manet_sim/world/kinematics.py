"""Where every robot is at the current simulated time.

Each robot follows a Trajectory; the segment in force for every robot is kept
in arrays so that the positions of the whole team at any instant are one
vectorised polynomial evaluation. Segment changes are scheduled as single
timeouts with a callback; a newer trajectory for the same robot makes the
older callbacks stale (generation counter) instead of cancelling events.
"""

from __future__ import annotations

import numpy as np
import simpy

from ..core.trajectory import Trajectory


class Kinematics:
    def __init__(self, env: simpy.Environment, n: int):
        self.env = env
        self.t0 = np.zeros(n)
        self.t1 = np.full(n, np.inf)  # when each robot's segment in force ends
        self.coefs = np.zeros((n, 4, 2))
        self.trajectory: list[Trajectory | None] = [None] * n
        self._generation = [0] * n
        self._moving = [False] * n
        self._n_moving = 0
        self._version = 0
        self._cached_at: tuple[float, int] | None = None
        self._cached: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._xy_at: tuple[float, int] | None = None
        self._xy: tuple[np.ndarray, np.ndarray] | None = None

    def follow(self, i: int, trajectory: Trajectory) -> None:
        """Robot i follows ``trajectory`` from now on."""
        self._generation[i] += 1
        self.trajectory[i] = trajectory
        self._install(i, self._generation[i], self.env.now)

    def _install(self, i: int, generation: int, at: float) -> None:
        if generation != self._generation[i]:
            return  # superseded by a newer trajectory
        t0, t1, coefs = self.trajectory[i].segment(at)
        self.t0[i] = t0
        self.t1[i] = t1
        self.coefs[i] = coefs
        moving = bool(np.any(coefs[1:]))
        self._n_moving += moving - self._moving[i]
        self._moving[i] = moving
        self._version += 1
        if t1 < np.inf:
            ev = self.env.timeout(t1 - self.env.now)
            ev.callbacks.append(lambda _ev: self._advance(i, generation, t1))

    def _advance(self, i: int, generation: int, t1: float) -> None:
        """The segment that ended at t1 gives way to the next, unless a newer
        trajectory, or a late catch-up (``_catch_up``), already replaced it."""
        if generation == self._generation[i] and self.t1[i] == t1:
            self._install(i, generation, max(t1, self.env.now))

    def _catch_up(self, now: float) -> None:
        """Live mode: time may pass a segment's end before its timer runs;
        never extrapolate a cubic past its end. (Under SimPy the timer always
        runs first, so this finds nothing.)"""
        for i in np.flatnonzero(self.t1 < now).tolist():
            self._install(i, self._generation[i], now)

    def epoch(self):
        """A key that changes whenever any robot's position may have changed:
        the trajectory version alone while the whole team stands still, the
        version and the time while anyone moves."""
        return self._version if self._n_moving == 0 else (self._version, self.env.now)

    def _tau(self, now: float) -> np.ndarray:
        return (now - self.t0)[:, None]

    def _position(self, tau: np.ndarray) -> np.ndarray:
        """The one position formula: ``state`` and ``xy`` must agree bit for bit."""
        c = self.coefs
        return c[:, 0] + tau * (c[:, 1] + tau * (c[:, 2] + tau * c[:, 3]))

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations of all robots now: (N, 2) each.

        The result is cached until time moves or a trajectory changes; callers
        must not modify it.
        """
        now = self.env.now  # read once: in live mode it moves on while we compute
        key = (now, self._version)
        if key != self._cached_at:
            self._catch_up(now)
            key = (now, self._version)
            tau, c = self._tau(now), self.coefs
            p = self._position(tau)
            v = c[:, 1] + tau * (2 * c[:, 2] + 3 * tau * c[:, 3])
            a = 2 * c[:, 2] + 6 * tau * c[:, 3]
            self._cached_at, self._cached = key, (p, v, a)
        return self._cached

    def positions(self) -> np.ndarray:
        return self.state()[0]

    def xy(self) -> tuple[np.ndarray, np.ndarray]:
        """x and y of all robots now as two contiguous arrays (for the radio's
        per-message range checks); cached like ``state``."""
        now = self.env.now
        key = (now, self._version)
        if key != self._xy_at:
            self._catch_up(now)
            key = (now, self._version)
            p = self._cached[0] if key == self._cached_at else self._position(self._tau(now))
            self._xy_at, self._xy = key, (np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]))
        return self._xy
