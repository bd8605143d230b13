"""Deliveries per second of the project's radio against a bare SimPy flood.

A flood: robot 0 broadcasts; every robot rebroadcasts the first copy of each
flood it hears. The bare baseline does the same on precomputed neighbour
lists with one timeout plus callback per delivery and nothing else; the
project's radio checks ranges at send time, draws delays and records every
broadcast in the message log. Both run in this process, alternately, and the
best of several repeats is kept. Each layout runs twice: with one delay for
every delivery (``constant``), and with a delay per receiver, uniform on
2-20 ms (``uniform``), where every delivery is an event of its own on both
sides.

    python benchmarks/radio_throughput.py [--repeats 3] [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np
import simpy
from baseline import bare_flood, neighbour_lists

from manet_sim.core.trajectory import resting
from manet_sim.scenario.model import ConstantDelay, UniformDelay
from manet_sim.trace import MessageLog
from manet_sim.world.kinematics import Kinematics
from manet_sim.world.radio import Radio

DELAY = 0.002
SPREAD = 0.018  # s: per-receiver delays are uniform on [DELAY, DELAY + SPREAD]
TARGET_DELIVERIES = 400_000


@dataclass(frozen=True)
class Flood:
    KIND = "FLOOD"
    n: int


def layout(kind: str, n: int) -> tuple[np.ndarray, float]:
    if kind == "everyone-in-range":
        angle = np.arange(n) * 2 * math.pi / n
        return np.c_[np.cos(angle), np.sin(angle)], 3.0
    side = math.ceil(math.sqrt(n))
    idx = np.arange(n)
    return np.c_[idx % side, idx // side].astype(float), 1.05  # 4-neighbour grid


def bare_run(points, rng, floods, spread: float = 0.0) -> tuple[int, float]:
    return bare_flood(neighbour_lists(points, rng), floods, 1.0, DELAY, spread)


def radio_flood(points, rng, floods, spread: float = 0.0) -> tuple[int, float]:
    env = simpy.Environment()
    n = len(points)
    kin = Kinematics(env, n)
    for i, p in enumerate(points):
        kin.follow(i, resting(p))
    log = MessageLog()
    delay = UniformDelay(DELAY, DELAY + spread) if spread > 0 else ConstantDelay(DELAY)
    radio = Radio(env, kin, np.full(n, rng), delay, 0.0, 0, log)
    seen = [-1] * n
    count = 0

    def handler(j):
        def on(msg):
            nonlocal count
            count += 1
            if seen[j] != msg.n:
                seen[j] = msg.n
                radio.broadcast(j, msg)
        return on

    for j in range(n):
        radio.attach(j, {Flood: handler(j)})

    def source():
        for f in range(floods):
            seen[0] = f
            radio.broadcast(0, Flood(f))
            yield env.timeout(1.0)

    env.process(source())
    t0 = time.perf_counter()
    env.run()
    return count, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="N = 16 and 100 only")
    args = parser.parse_args()
    sizes = (16, 100) if args.quick else (16, 100, 500)
    print(f"{'layout':<18} {'delays':<8} {'N':>5} {'deliv/flood':>11} {'bare deliv/s':>13} "
          f"{'radio deliv/s':>14} {'ratio':>6}")
    for kind in ("everyone-in-range", "sparse-grid"):
        for delays, spread in (("constant", 0.0), ("uniform", SPREAD)):
            for n in sizes:
                points, rng = layout(kind, n)
                per_flood = sum(len(x) for x in neighbour_lists(points, rng))
                floods = max(1, TARGET_DELIVERIES // per_flood)
                bare, ours = [], []
                for _ in range(args.repeats):
                    c_b, t_b = bare_run(points, rng, floods, spread)
                    c_r, t_r = radio_flood(points, rng, floods, spread)
                    assert c_b == c_r == per_flood * floods, (c_b, c_r, per_flood * floods)
                    bare.append(c_b / t_b)
                    ours.append(c_r / t_r)
                b, r = max(bare), max(ours)
                print(f"{kind:<18} {delays:<8} {n:>5} {per_flood:>11} {b:>13,.0f} {r:>14,.0f} "
                      f"{r / b:>6.2f}")


if __name__ == "__main__":
    main()
