"""Routing at scale: the SYNC flood of Algorithms 1–2 on moving teams.

Robots move on random waypoints (time-optimal straight legs, u = a = 1) in a
square whose side keeps the mean radio degree near 10 (range 3 m), so the
graph is mostly connected. Only routing runs (beacons off, no planner, no
trace sampling). Each size runs in its own process so that peak memory is
its own. The baseline is a bare SimPy flood in the same process: the same
number of rounds over the neighbour lists of the starting positions, one
timeout plus callback per delivery and nothing else.

    python benchmarks/routing_scale.py [--sizes 16,100,500,1000] [--seconds 60]
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

import numpy as np
import simpy
from baseline import bare_flood, counting_events, neighbour_lists

from manet_sim.core.motion import direct_trajectory
from manet_sim.core.routing import Router
from manet_sim.core.streams import stream
from manet_sim.core.trajectory import resting, then
from manet_sim.scenario.model import ConstantDelay, Robot, RobotParams
from manet_sim.trace import MessageLog
from manet_sim.world.kinematics import Kinematics
from manet_sim.world.radio import Radio
from manet_sim.world.robot import RobotAgent, RoutingTable

RANGE, TS, DELAY, DEGREE = 3.0, 0.5, 0.002, 10.0


def box_side(n: int) -> float:
    return math.sqrt(n * math.pi * RANGE**2 / DEGREE)


def waypoints(rng, start, side, until):
    """A random-waypoint trajectory from ``start`` covering [0, until]."""
    traj, p = resting(start, 0.0), np.asarray(start, float)
    while traj.t_end < until:
        goal = rng.uniform(0, side, 2)
        leg = direct_trajectory(p, goal, 1.0, 1.0, t0=traj.t_end)
        traj, p = then(traj, leg), goal
    return traj


def routing_run(n: int, seconds: float, seed: int = 0) -> dict:
    rng = stream(seed, "benchmark.waypoints")
    side = box_side(n)
    starts = rng.uniform(0, side, (n, 2))
    env = simpy.Environment(initial_time=-TS)
    kin = Kinematics(env, n)
    log = MessageLog()
    radio = Radio(env, kin, np.full(n, RANGE), ConstantDelay(DELAY), 0.0, seed, log)
    table = RoutingTable(n)
    ids = tuple(range(n))
    index_of = {i: i for i in ids}
    params = RobotParams(comm_range=RANGE)
    agents = []
    for i in ids:
        spec = Robot(i, tuple(starts[i]), tuple(starts[i]), params)
        agent = RobotAgent(env, i, spec, radio, kin, Router(i, ids, 0, TS), table, index_of,
                           sensed=lambda _i: np.empty(0, dtype=int))
        kin.follow(i, waypoints(rng, starts[i], side, seconds))
        agents.append(agent)
        env.process(agent.run(TS, beacon_period=1e9, Tc=TS, depart_at=np.inf))
    with counting_events() as events:
        t0 = time.perf_counter()
        env.run(until=seconds)
        wall = time.perf_counter() - t0
    delivered = sum(c["delivered"] for c in log.counts(seconds).values())
    rounds = int(seconds / TS) + 1
    bare_count, bare_seconds = bare_flood(neighbour_lists(starts, RANGE), rounds, TS, DELAY)
    bare = bare_count / bare_seconds
    return {"n": n, "wall_s": wall, "events": events[0], "delivered": delivered,
            "broadcasts": len(log), "sim_per_wall": seconds / wall,
            "bare_deliveries_per_s": bare, "peak_mib": resource.getrusage(
                resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="16,100,500,1000")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--case", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case is not None:
        print(json.dumps(routing_run(args.case, args.seconds)))
        return
    print(f"{'N':>5} {'wall s':>7} {'events/s':>10} {'deliv/s':>10} {'sim s/wall s':>12} "
          f"{'peak MiB':>9} {'bare deliv/s':>13} {'ratio':>6}")
    for n in (int(x) for x in args.sizes.split(",")):
        out = subprocess.run([sys.executable, __file__, "--case", str(n), "--seconds",
                              str(args.seconds)], capture_output=True, text=True, check=True)
        r = json.loads(out.stdout)
        rate = r["delivered"] / r["wall_s"]
        print(f"{n:>5} {r['wall_s']:>7.2f} {r['events'] / r['wall_s']:>10,.0f} {rate:>10,.0f} "
              f"{r['sim_per_wall']:>12.1f} {r['peak_mib']:>9.0f} "
              f"{r['bare_deliveries_per_s']:>13,.0f} {rate / r['bare_deliveries_per_s']:>6.2f}")


if __name__ == "__main__":
    main()
