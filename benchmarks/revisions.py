"""Whole runs of scenarios under two revisions of the code, in one process.

The machine's speed swings by a factor of two from one hour to the next, so
a wall time measured today cannot be set against one measured yesterday.
This script measures the ratio instead: it copies the package as it is at
``--base`` (any git revision) out of the repository under another name, then
simulates each scenario under the base and under the working tree in turn,
alternating which goes first, and sums the CPU time of ``simulate`` (world
and metrics, no files, no plots) for each. Both copies keep their own caches.

It prints, per scenario, each revision's CPU times, the ratio of the sums
(working tree over base), and what each run gave (fingerprint prefix,
feasible, collisions, travel time, solves), so that a speed-up that changes
behaviour shows as such. One untimed run per revision comes first (lazy
imports, caches).

With ``--qps K`` it also times the safe planner's problem alone: the
situations of ``planner_solve.py`` (knots 4 and 3 neighbours, its seed),
each solved by both revisions' ``core.corridor.solve`` in turn, ten at a
time, alternating which goes first; it prints the median of each and the
largest distance between the two plans (they differ in the last bits when
the arithmetic changed).

    python benchmarks/revisions.py --base REV [--repeats 4] [--qps 200] [SCENARIO.yaml ...]
"""

from __future__ import annotations

import argparse
import importlib
import io
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE_NAME = "manet_sim_base"


def base_package(rev: str, into: Path):
    """The package ``manet_sim`` as at ``rev``, importable as BASE_NAME (every
    import inside the package is relative)."""
    archive = subprocess.run(["git", "archive", rev, "manet_sim"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    (into / "manet_sim").rename(into / BASE_NAME)
    sys.path.insert(0, str(into))
    return importlib.import_module(BASE_NAME)


def one_run(package, path: Path) -> tuple[float, tuple]:
    scenario = package.load_scenario(path)
    t0 = time.process_time()
    result = package.simulate(scenario)
    seconds = time.process_time() - t0
    s = result.summary
    return seconds, (s["fingerprint"][:8], s["feasible"], s["collisions"], s["travel_time_s"],
                     s["solver"]["solves"] if s.get("solver") else None)


def qps(base_corridor, count: int, rev: str) -> None:
    """Median solve times of ``count`` of planner_solve.py's safe problems
    (knots 4, 3 neighbours) under both revisions, interleaved."""
    import numpy as np

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import planner_solve
    from manet_sim.core import corridor
    rng = np.random.default_rng(100 * 4 + 3)  # planner_solve.py's seed for knots 4, 3 neighbours
    problems = [planner_solve.safe_problem(planner_solve.instance(rng, 3, 4), 4)
                for _ in range(count)]
    times = {"base": np.zeros(count), "tree": np.zeros(count)}
    solvers = (("base", base_corridor.solve), ("tree", corridor.solve))
    for name, solve in solvers:  # untimed: caches
        solve(problems[0])
    far = 0.0
    for first in range(0, count, 10):
        chunk = range(first, min(first + 10, count))
        for name, solve in (solvers if first // 10 % 2 else solvers[::-1]):
            for i in chunk:
                t0 = time.perf_counter()
                solve(problems[i])
                times[name][i] = time.perf_counter() - t0
        for i in chunk:
            a, b = base_corridor.solve(problems[i]), corridor.solve(problems[i])
            if a.ok and b.ok:
                ts = np.linspace(problems[i].t0, problems[i].t0 + problems[i].horizon, 41)
                far = max(far, float(np.abs(a.trajectory.positions(ts)
                                            - b.trajectory.positions(ts)).max()))
    med = {k: float(np.median(v)) * 1e3 for k, v in times.items()}
    print(f"safe QP, knots 4, 3 neighbours, {count} problems: median base {rev} "
          f"{med['base']:.3f} ms, tree {med['tree']:.3f} ms, tree / base "
          f"{med['tree'] / med['base']:.3f}; plans at most {far:.1e} m apart\n")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="git revision to compare against")
    ap.add_argument("--repeats", type=int, default=4, help="runs per revision and scenario")
    ap.add_argument("--qps", type=int, default=0, help="also time this many safe QPs")
    ap.add_argument("scenarios", nargs="*", type=Path)
    args = ap.parse_args(argv)
    import manet_sim
    with tempfile.TemporaryDirectory() as tmp:
        base = base_package(args.base, Path(tmp))
        if args.qps:
            qps(importlib.import_module(BASE_NAME + ".core.corridor"), args.qps, args.base)
        print(f"base {args.base} against the working tree, {args.repeats} runs each, CPU s")
        for path in args.scenarios:
            times: dict[str, list[float]] = {"base": [], "tree": []}
            got: dict[str, tuple] = {}
            one_run(base, path)
            one_run(manet_sim, path)
            for i in range(args.repeats):
                order = (("base", base), ("tree", manet_sim))
                for name, package in (order if i % 2 else order[::-1]):
                    seconds, got[name] = one_run(package, path)
                    times[name].append(seconds)
            ratio = sum(times["tree"]) / sum(times["base"])
            print(f"\n{path}: tree / base = {ratio:.3f}")
            for name in ("base", "tree"):
                runs = " ".join(f"{t:.2f}" for t in times[name])
                fp, feasible, coll, travel, solves = got[name]
                print(f"  {name:4s} {runs}   fingerprint {fp} feasible {feasible} "
                      f"collisions {coll} travel {travel} s solves {solves}")


if __name__ == "__main__":
    main()
