"""The baseline both network benchmarks measure against: a bare SimPy flood.

Robot 0 starts a flood every ``period``; each robot passes on the first copy
of each flood it hears to its precomputed neighbours, one timeout plus one
callback per delivery and nothing else (no range checks, no protocol).
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np
import simpy

from manet_sim.core.geometry import in_range, squared_distances


def neighbour_lists(points: np.ndarray, comm_range: float) -> list[list[int]]:
    out = []
    for i in range(len(points)):
        mask = in_range(squared_distances(points, i), comm_range, comm_range)
        mask[i] = False
        out.append(np.flatnonzero(mask).tolist())
    return out


@contextmanager
def counting_events():
    """Count every event SimPy schedules while the block runs, through its
    public ``Environment.schedule`` (SimPy has no public counter): yields a
    one-item list holding the count."""
    count = [0]
    schedule = simpy.Environment.schedule

    def counted(self, event, priority=simpy.events.NORMAL, delay=0):
        count[0] += 1
        return schedule(self, event, priority, delay)
    simpy.Environment.schedule = counted
    try:
        yield count
    finally:
        simpy.Environment.schedule = schedule


def bare_flood(nbrs: list[list[int]], floods: int, period: float, delay: float,
               spread: float = 0.0, seed: int = 0) -> tuple[int, float]:
    """Run the floods; return (deliveries, wall seconds). With ``spread``,
    each delivery has its own delay, uniform on [delay, delay + spread]
    (one draw per broadcast for all its receivers)."""
    env = simpy.Environment()
    seen = [-1] * len(nbrs)
    count = 0
    rng = np.random.default_rng(seed)

    def broadcast(i, f):
        if spread > 0:
            for j, d in zip(nbrs[i], rng.uniform(delay, delay + spread, len(nbrs[i])).tolist()):
                env.timeout(d, (j, f)).callbacks.append(deliver)
            return
        for j in nbrs[i]:
            env.timeout(delay, (j, f)).callbacks.append(deliver)

    def deliver(ev):
        nonlocal count
        count += 1
        j, f = ev.value
        if seen[j] != f:
            seen[j] = f
            broadcast(j, f)

    def source():
        for f in range(floods):
            seen[0] = f
            broadcast(0, f)
            yield env.timeout(period)

    env.process(source())
    t0 = time.perf_counter()
    env.run()
    return count, time.perf_counter() - t0


def reference_rates(repeats: int = 3) -> tuple[float, float]:
    """How fast this machine is right now, on work that does not change with
    the project: deliveries per second of the bare flood on a 100-robot
    grid, and microseconds per small-array numpy step (one einsum, one
    concatenate and one hypot on the sizes a planning round uses), each the
    best of ``repeats``. A slow hour shows as a lower rate and more
    microseconds, so pages written at different times can be compared."""
    side = 10
    idx = np.arange(side * side)
    points = np.c_[idx % side, idx // side].astype(float)
    nbrs = neighbour_lists(points, 1.05)
    floods = 1000
    rate = max(count / seconds for count, seconds in
               (bare_flood(nbrs, floods, 1.0, 0.002) for _ in range(repeats)))
    rng = np.random.default_rng(0)
    maps, coefs = rng.normal(size=(24, 4, 4)), rng.normal(size=(24, 4, 2))
    steps = 5000
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            pts = np.einsum("pab,pbd->pad", maps, coefs)
            both = np.concatenate([pts, coefs])
            np.hypot(both[..., 0], both[..., 1])
        best = min(best, time.perf_counter() - t0)
    return rate, best / steps * 1e6


def reference_lines(start: tuple[float, float], end: tuple[float, float]) -> str:
    """``reference_rates`` taken at the start and at the end of a benchmark,
    as the lines it prints."""
    return ("machine reference (work that does not change with the project; a slower hour "
            "shows as fewer deliveries and more microseconds):\n"
            f"  bare SimPy flood, 100-robot grid: {start[0]:,.0f} deliveries/s at the start, "
            f"{end[0]:,.0f} at the end\n"
            f"  small-array numpy step: {start[1]:.1f} us at the start, {end[1]:.1f} us "
            "at the end")
