"""Per-sample graph metrics: scipy.sparse.csgraph against networkx.

    python benchmarks/metrics_speed.py [--repeats 3]

``metrics.disconnected`` finds, at every trace sample, the robots with no
path to the leader in the true unit-disk graph. It uses connected components
from ``scipy.sparse.csgraph``; ``metrics.disconnected_reference`` does the
same with networkx, as before, and the tests check that both agree. This
script times both, in this process and alternately (best of ``--repeats``),
on the 16-robot scenario's trace and on random teams of 64, 256 and 1024
robots with 200 samples each, and prints the times and the speed-up. It
does the same for ``checks.layer_stretch`` (one multi-source BFS over all
samples) against ``checks.layer_stretch_reference`` (networkx, per sample).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import manet_sim
from manet_sim.checks import layer_stretch, layer_stretch_reference
from manet_sim.metrics import disconnected, disconnected_reference

ROOT = Path(__file__).resolve().parents[1]


def random_trace(base, n: int, samples: int, seed: int):
    """A trace shaped like ``base`` with n robots spread so that the mean
    radio degree is about 6, moving at random."""
    rng = np.random.default_rng(seed)
    side = float(np.sqrt(n * np.pi * 9.0 / 6.0))
    pos = rng.uniform(0, side, size=(1, n, 2)) + np.cumsum(
        rng.normal(scale=0.05, size=(samples, n, 2)), axis=0)
    k = samples
    return dataclasses.replace(
        base, ids=tuple(range(n)), t=np.arange(k) * 0.05, pos=pos,
        vel=np.zeros_like(pos), acc=np.zeros_like(pos),
        layer=np.zeros((k, n), int), access=np.zeros((k, n), int),
        stamp=np.zeros((k, n, 3), int), alive=np.ones((k, n), bool),
        leader=np.zeros(k, int), goal=np.zeros((n, 2)), radius=np.full(n, 0.15),
        comm_range=np.full(n, 3.0), max_speed=np.ones(n), max_accel=np.ones(n))


def best(fn, trace, repeats: int) -> float:
    out = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(trace)
        out = min(out, time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    base = manet_sim.simulate(manet_sim.load_scenario(
        ROOT / "scenarios" / "paper-16-robots.yaml")).trace
    cases = [("paper-16", base)] + [(f"random N={n}", random_trace(base, n, 200, n))
                                   for n in (64, 256, 1024)]
    for title, fast_fn, slow_fn, same in (
            ("comm failure (metrics.disconnected)", disconnected, disconnected_reference,
             np.array_equal),
            ("layer stretch (checks.layer_stretch)", layer_stretch, layer_stretch_reference,
             lambda a, b: a == b)):
        print(title)
        print(f"{'trace':<16} {'samples':>7} {'networkx s':>10} {'csgraph s':>9} {'speed-up':>8}")
        for name, trace in cases:
            assert same(fast_fn(trace), slow_fn(trace))
            slow = best(slow_fn, trace, args.repeats)
            fast = best(fast_fn, trace, args.repeats)
            print(f"{name:<16} {len(trace.t):>7} {slow:>10.3f} {fast:>9.3f} {slow / fast:>7.1f}x")


if __name__ == "__main__":
    main()
