"""Solve times of the planner's problem P_n, and the wall time of scenario 1.

Random instances: a robot somewhere along its way (speed and acceleration
within limits) with a goal 2–10 m off, and 0–3 higher-priority neighbours
on straight runs that cross its way 1–3 m ahead. Each instance is solved
cold (no previous plan); the robot then follows the plan for Tc and the next
problem is solved warm (from the previous plan), as in a planning round. The
table gives median, p90 and p99 solve times in ms on one core and the share
of solves that ended feasible. Then scenario 1 is simulated end to end
(world and metrics, no files, no plots) under each algorithm.

    python benchmarks/planner_solve.py [--instances 200]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import manet_sim
from manet_sim.core.motion import direct_trajectory
from manet_sim.core.planner import Problem, solve

ROOT = Path(__file__).resolve().parents[1]
TP, TC = 2.0, 0.5


def instance(rng: np.random.Generator, neighbours: int, knots: int):
    heading = rng.uniform(0, 2 * np.pi)
    e = np.array([np.cos(heading), np.sin(heading)])
    p0 = np.zeros(2)
    v0 = e * rng.uniform(0.0, 0.8)  # a state the limits can still handle
    a0 = rng.normal(size=2) * 0.3
    a0 *= min(1.0, 0.9 / max(np.linalg.norm(a0), 1e-9))
    goal = e * rng.uniform(2.0, 10.0) + rng.normal(size=2)
    avoid = []
    for _ in range(neighbours):
        cross = p0 + e * rng.uniform(1.0, 3.0)
        side = np.array([-e[1], e[0]]) * rng.choice([-1.0, 1.0])
        start = cross + side * rng.uniform(1.5, 3.0)
        avoid.append((direct_trajectory(start, 2 * cross - start, 1.0, 1.0), 0.3))
    return Problem(0.0, p0, v0, a0, goal, TP, knots, 1.0, 1.0, avoid=tuple(avoid))


def solve_times(knots: int, neighbours: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    cold, warm, ok_cold, ok_warm = [], [], 0, 0
    for _ in range(count):
        pb = instance(rng, neighbours, knots)
        first = solve(pb)
        cold.append(first.seconds)
        ok_cold += first.ok
        p, v, a = first.trajectory.state(TC)
        nxt = dataclasses.replace(pb, t0=TC, position=p, velocity=v, acceleration=a)
        second = solve(nxt, warm=first.trajectory)
        warm.append(second.seconds)
        ok_warm += second.ok
    return np.array(cold) * 1e3, np.array(warm) * 1e3, ok_cold / count, ok_warm / count


def scenario_1_wall_times(repeats: int = 3) -> dict:
    base = manet_sim.load_scenario(ROOT / "scenarios" / "paper-4-robots.yaml")
    out = {}
    for algorithm in ("direct", "collision-only", "fixed-topology", "adaptive"):
        s = dataclasses.replace(base, algorithm=algorithm)
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            manet_sim.simulate(s)
            best = min(best, time.perf_counter() - t0)
        out[algorithm] = best
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=200)
    args = parser.parse_args()
    print(f"{'knots':>5} {'nbrs':>4} {'start':>5} {'median ms':>9} {'p90 ms':>7} {'p99 ms':>7} "
          f"{'feasible':>8}")
    for knots in (4, 8):
        for neighbours in range(4):
            cold, warm, ok_c, ok_w = solve_times(knots, neighbours, args.instances,
                                                 seed=100 * knots + neighbours)
            for label, ms, ok in (("cold", cold, ok_c), ("warm", warm, ok_w)):
                print(f"{knots:>5} {neighbours:>4} {label:>5} {np.median(ms):>9.2f} "
                      f"{np.percentile(ms, 90):>7.2f} {np.percentile(ms, 99):>7.2f} {ok:>8.1%}")
    print()
    print("scenario 1, whole simulation (world + metrics), best of 3:")
    for algorithm, seconds in scenario_1_wall_times().items():
        print(f"  {algorithm:<15} {seconds:.2f} s")


if __name__ == "__main__":
    main()
