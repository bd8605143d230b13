"""Whole runs as the team grows: `adaptive` planning, then routing alone.

    python benchmarks/scaling.py [--plan 4,16,64,256] [--route 1024,4096]
                                 [--seconds 20] [--route-seconds 30] [--no-profile]
                                 [--shipped paper-16-robots,team-32] [--repeats 3]
                                 [--mission 256]

Planning runs: `adaptive` with the default (`safe`) planner on generated
crossing-columns layouts (``robots: {generate: crossing-columns, count: N}``,
spacing 1.5 m, robot 1 leading), cut at ``--seconds`` of simulated time, one
process per size so that peak memory is its own. For each N it prints wall
time, simulated time, simulated seconds per wall second, planning rounds,
median and p99 round time, events scheduled and peak memory.

Routing runs: the SYNC flood of Algorithms 1-2 alone on moving teams of
``--route`` sizes (``routing_scale.py``'s runner), with the same columns
(no rounds).

Shipped scenarios: each of ``--shipped`` (files in scenarios/) run whole
with ``manet_sim.simulate`` (the world and its metrics, no files), the
best wall time of ``--repeats`` runs in one process: simulated seconds per
wall second, against issue 14's targets (paper-16 20x, team-32 5x).

Mission: ``--mission`` robots (0: none) on the crossing-columns layout run
until every robot has arrived (t_max 120 s), in a process of its own: wall
time, travel time, collisions and peak memory, against issue 14's target
(256 robots without a collision in under 10 minutes and 8 GB).

Then the growth exponent: the slope of log(wall seconds per simulated
second) against log N, fitted over the planning sizes from 16 up, and a
profile of the N = 64 run (or the largest planning size below it), run again
on its own so that the profiler does not slow the timed row: the top 10
functions by cumulative time.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from baseline import counting_events, reference_lines, reference_rates

HERE = Path(__file__).resolve().parent


def plan_run(n: int, seconds: float, profile: bool = False) -> dict:
    import manet_sim
    doc = {"name": f"scaling-{n}", "leader": 1, "algorithm": "adaptive", "seed": 0,
           "robots": {"generate": "crossing-columns", "count": n, "spacing": 1.5},
           "time": {"t_max": seconds}}
    scenario = manet_sim.load_scenario(doc)
    prof = cProfile.Profile() if profile else None
    with counting_events() as events:
        t0 = time.perf_counter()
        if prof:
            prof.enable()
        result = manet_sim.simulate(scenario)
        if prof:
            prof.disable()
        wall = time.perf_counter() - t0
    rounds = result.trace.rounds.rows
    ms = np.array([r[7] for r in rounds]) if rounds else np.zeros(1)
    out = {"n": n, "wall_s": wall, "sim_s": float(result.summary["t_end"]),
           "rounds": len(rounds), "median_ms": float(np.median(ms)),
           "p99_ms": float(np.percentile(ms, 99)), "events": events[0],
           "collisions": result.summary["collisions"],
           "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    if prof:
        text = io.StringIO()
        pstats.Stats(prof, stream=text).sort_stats("cumulative").print_stats(10)
        out["profile"] = text.getvalue()
    return out


def shipped_run(name: str, repeats: int) -> dict:
    import manet_sim
    scenario = manet_sim.load_scenario(HERE.parent / "scenarios" / f"{name}.yaml")
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = manet_sim.simulate(scenario)
        best = min(best, time.perf_counter() - t0)
    s = result.summary
    return {"name": name, "wall_s": best, "sim_s": float(s["t_end"]), "feasible": s["feasible"],
            "collisions": s["collisions"]}


def mission_run(n: int) -> dict:
    import manet_sim
    doc = {"name": f"mission-{n}", "leader": 1, "algorithm": "adaptive", "seed": 0,
           "robots": {"generate": "crossing-columns", "count": n, "spacing": 1.5},
           "time": {"t_max": 120.0}}
    scenario = manet_sim.load_scenario(doc)
    t0 = time.perf_counter()
    s = manet_sim.simulate(scenario).summary
    return {"n": n, "wall_s": time.perf_counter() - t0, "travel_s": s["travel_time_s"],
            "feasible": s["feasible"], "collisions": s["collisions"],
            "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def route_run(n: int, seconds: float) -> dict:
    sys.path.insert(0, str(HERE))
    from routing_scale import routing_run
    r = routing_run(n, seconds)
    return {"n": n, "wall_s": r["wall_s"], "sim_s": seconds, "rounds": None, "median_ms": None,
            "p99_ms": None, "events": r["events"], "collisions": None,
            "peak_mib": r["peak_mib"]}


def in_process(kind: str, n, seconds: float, profile: bool) -> dict:
    cmd = [sys.executable, __file__, "--case", kind, str(n), str(seconds)]
    if profile:
        cmd.append("--profile-case")
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def row(kind: str, r: dict) -> str:
    def f(x, spec):
        width = int("".join(c for c in spec.split(".")[0] if c.isdigit()) or 0)
        return "-".rjust(width) if x is None else format(x, spec)
    return (f"{kind:<8} {r['n']:>5} {r['wall_s']:>8.1f} {r['sim_s']:>6.1f} "
            f"{r['sim_s'] / r['wall_s']:>9.3f} {f(r['rounds'], '>7')} "
            f"{f(r['median_ms'], '>9.2f')} {f(r['p99_ms'], '>8.2f')} {r['events']:>10,} "
            f"{r['peak_mib']:>8.0f} {f(r['collisions'], '>5')}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plan", default="4,16,64,256")
    ap.add_argument("--route", default="1024,4096")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--route-seconds", type=float, default=30.0)
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--shipped", default="paper-16-robots,team-32")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--mission", type=int, default=256)
    ap.add_argument("--case", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--profile-case", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        kind = args.case[0]
        if kind == "shipped":
            r = shipped_run(args.case[1], int(float(args.case[2])))
        elif kind == "mission":
            r = mission_run(int(args.case[1]))
        else:
            n, seconds = int(args.case[1]), float(args.case[2])
            r = plan_run(n, seconds, args.profile_case) if kind == "plan" else route_run(n, seconds)
        print(json.dumps(r))
        return
    start_ref = reference_rates()
    plan = [int(x) for x in args.plan.split(",") if x]
    route = [int(x) for x in args.route.split(",") if x]
    profiled = max([n for n in plan if n <= 64], default=None)
    print(f"{'run':<8} {'N':>5} {'wall s':>8} {'sim s':>6} {'sim/wall':>9} {'rounds':>7} "
          f"{'median ms':>9} {'p99 ms':>8} {'events':>10} {'peak MiB':>8} {'coll.':>5}",
          flush=True)
    results = []
    for n in plan:
        r = in_process("plan", n, args.seconds, False)
        results.append(r)
        print(row("adaptive", r), flush=True)
    # the profile in a run of its own: cProfile slows what it watches, and the
    # timed rows above feed the growth exponent
    profile = None if args.no_profile or profiled is None else \
        in_process("plan", profiled, args.seconds, True).get("profile")
    for n in route:
        print(row("routing", in_process("route", n, args.route_seconds, False)), flush=True)
    fit = [(r["n"], r["wall_s"] / r["sim_s"]) for r in results if r["n"] >= 16]
    if len(fit) >= 2:
        x, y = np.log([f[0] for f in fit]), np.log([f[1] for f in fit])
        slope = float(np.polyfit(x, y, 1)[0])
        print(f"\ngrowth exponent of wall s per simulated s in N, N = "
              f"{fit[0][0]}..{fit[-1][0]}: {slope:.2f}")
    shipped = [x for x in args.shipped.split(",") if x]
    if shipped:
        print(f"\nshipped scenarios, whole runs (best of {args.repeats}):\n"
              f"{'scenario':<18} {'wall s':>7} {'sim s':>6} {'sim/wall':>9} {'feasible':>8} "
              f"{'coll.':>5}")
        for name in shipped:
            r = in_process("shipped", name, args.repeats, False)
            print(f"{r['name']:<18} {r['wall_s']:>7.2f} {r['sim_s']:>6.2f} "
                  f"{r['sim_s'] / r['wall_s']:>9.2f} {str(r['feasible']):>8} {r['collisions']:>5}",
                  flush=True)
    if args.mission > 0:
        r = in_process("mission", args.mission, 0.0, False)
        travel = "-" if r["travel_s"] is None else f"{r['travel_s']:.1f}"
        print(f"\nmission: {r['n']} robots, crossing columns, until all arrive: wall "
              f"{r['wall_s']:.1f} s, travel {travel} s, feasible {r['feasible']}, collisions "
              f"{r['collisions']}, peak {r['peak_mib']:.0f} MiB", flush=True)
    print("\n" + reference_lines(start_ref, reference_rates()))
    if profile:
        print(f"\nprofile of the N = {profiled} run, top 10 by cumulative time:\n{profile}")


if __name__ == "__main__":
    main()
