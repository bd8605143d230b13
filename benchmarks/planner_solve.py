"""Solve times of the planner's problem P_n on both paths, the QP solvers
compared on the safe path's own instances, and the wall time of scenario 1.

Random situations: a robot somewhere along its way (speed and acceleration
within limits) with a goal 2-10 m off, and 0-3 neighbours on straight runs
that cross its way 1-3 m ahead. The same situations go to both paths:

* `paper` (SLSQP, ``core.planner``): the neighbours are higher-priority
  robots to keep 0.3 m from; each situation is solved cold (no previous
  plan), then, after following the plan for Tc, warm (from it);
* `safe` (a QP, ``core.corridor``, solved by DAQP): the robot is committed
  to braking from its state, the separating lines come from that and each
  neighbour's run (``core.separation``), and the plan is leashed to 1.1 m.

The table gives median, p90 and p99 solve times in ms on one core and the
share of solves that ended feasible, per path, knots and neighbours. Each
situation is solved ``--repeats`` times on each path and its fastest solve
counts: the machine's speed swings within minutes (the machine reference at
the end shows by how much), and only ever adds time.

Then the QP solvers: every QP the safe path built above (knots 4 and 8) is
solved again by DAQP, quadprog, OSQP and Clarabel (those installed:
``pip install -e '.[bench]'``), timing the solver call alone, with the
objective each reaches against DAQP's and the largest row violation.
Last, scenario 1 is simulated end to end (world and metrics, no files, no
plots) under each algorithm.

    python benchmarks/planner_solve.py [--instances 200] [--qps 200] [--repeats 3]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np
from baseline import reference_lines, reference_rates

import manet_sim
from manet_sim.core import corridor
from manet_sim.core.motion import braking_trajectory, direct_trajectory
from manet_sim.core.planner import Problem, solve
from manet_sim.core.safe_round import THRESHOLD
from manet_sim.core.separation import canonical
from manet_sim.scenario.model import PROFILE_DEFAULTS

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


def solve_times(knots: int, neighbours: int, count: int, seed: int, repeats: int = 1):
    """SLSQP cold and warm on ``count`` situations: per situation the least
    time of ``repeats`` solves (ms), and the feasible shares."""
    rng = np.random.default_rng(seed)
    cold, warm, ok_cold, ok_warm = [], [], 0, 0
    for _ in range(count):
        pb = instance(rng, neighbours, knots)
        first = min((solve(pb) for _ in range(repeats)), key=lambda sol: sol.seconds)
        cold.append(first.seconds)
        ok_cold += first.ok
        p, v, a = first.trajectory.state(TC)
        nxt = dataclasses.replace(pb, t0=TC, position=p, velocity=v, acceleration=a)
        second = min((solve(nxt, warm=first.trajectory) for _ in range(repeats)),
                     key=lambda sol: sol.seconds)
        warm.append(second.seconds)
        ok_warm += second.ok
    return np.array(cold) * 1e3, np.array(warm) * 1e3, ok_cold / count, ok_warm / count


R = 0.15
LEASH = 1.1  # the leash of docs/safety.md at the paper's parameters
FOLLOW_SHARE = PROFILE_DEFAULTS["safe"]["follow_share"]  # the lines the safe planner draws


def safe_problem(pb: Problem, knots: int) -> corridor.Problem:
    """The same situation for the safe path: committed to braking from its
    state, with a separating line family against each neighbour's run."""
    own = braking_trajectory(pb.position, pb.velocity, 1.0, pb.t0)
    lines = []
    for i, (traj, _gap) in enumerate(pb.avoid):
        found = canonical(0, i + 1, own, traj, R, R, max(own.t_start, traj.t_start), THRESHOLD,
                          needed_from=pb.t0, share=FOLLOW_SHARE)
        if found is not None:
            lines.append(found)  # a Family, as decide() passes it
    return corridor.Problem(pb.t0, pb.position, pb.velocity, pb.acceleration, pb.goal, TP, knots,
                            1.0, 1.0, R, leash=LEASH, lines=tuple(lines))


class Recorder:
    """Wraps daqp.solve: keeps every QP it is given and the solver's own time."""

    def __init__(self):
        import daqp
        self.daqp = daqp
        self.original = daqp.solve
        self.qps: list[tuple] = []

    def __enter__(self):
        def solve_and_keep(H, f, A, b, bl, sense):
            self.qps.append((H.copy(), f.copy(), A.copy(), b.copy()))
            return self.original(H, f, A, b, bl, sense)
        self.daqp.solve = solve_and_keep
        return self

    def __exit__(self, *exc):
        self.daqp.solve = self.original


def safe_solve_times(knots: int, neighbours: int, count: int, seed: int, repeats: int = 1):
    """The safe path on the situations ``solve_times`` uses (same seed):
    per situation the least time of ``repeats`` solves (ms)."""
    rng = np.random.default_rng(seed)
    ms, ok = [], 0
    for _ in range(count):
        pb = safe_problem(instance(rng, neighbours, knots), knots)
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            sol = corridor.solve(pb)
            best = min(best, time.perf_counter() - t0)
        ms.append(best * 1e3)
        ok += sol.ok
    return np.array(ms), ok / count


def _run_daqp(daqp, H, f, A, b):
    bl = np.full(len(b), -1e30)
    sense = np.zeros(len(b), dtype=np.int32)
    t0 = time.perf_counter()
    z, _fval, status, _info = daqp.solve(H, f, A, b, bl, sense)
    dt = time.perf_counter() - t0
    return (np.asarray(z) if status >= 1 else None), dt


def _run_quadprog(quadprog, H, f, A, b):
    C, bb = np.ascontiguousarray(-A.T), np.ascontiguousarray(-b)
    t0 = time.perf_counter()
    try:
        z = quadprog.solve_qp(H, -f, C, bb, 0)[0]
    except ValueError:  # infeasible
        z = None
    return z, time.perf_counter() - t0


@contextlib.contextmanager
def _c_stdout_silenced():
    """OSQP's C code prints a line about polishing even with verbose off:
    send file descriptor 1 to /dev/null meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def _run_osqp(osqp, H, f, A, b):
    from scipy import sparse
    P, Am = sparse.triu(sparse.csc_matrix(H), format="csc"), sparse.csc_matrix(A)
    with _c_stdout_silenced():
        t0 = time.perf_counter()
        solver = osqp.OSQP()
        solver.setup(P=P, q=f, A=Am, l=np.full(len(b), -np.inf), u=b, verbose=False,
                     eps_abs=1e-6, eps_rel=1e-6, polishing=True, max_iter=10000)
        res = solver.solve()
        dt = time.perf_counter() - t0
    good = res.info.status_val in (1, 2)  # solved, solved inaccurate
    return (np.asarray(res.x) if good else None), dt


def _run_clarabel(clarabel, H, f, A, b):
    from scipy import sparse
    P, Am = sparse.triu(sparse.csc_matrix(H), format="csc"), sparse.csc_matrix(A)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    t0 = time.perf_counter()
    solver = clarabel.DefaultSolver(P, f, Am, b, [clarabel.NonnegativeConeT(len(b))], settings)
    res = solver.solve()
    dt = time.perf_counter() - t0
    good = str(res.status) in ("Solved", "AlmostSolved")
    return (np.asarray(res.x) if good else None), dt


SOLVERS = (("DAQP", "daqp", _run_daqp), ("quadprog", "quadprog", _run_quadprog),
           ("OSQP", "osqp", _run_osqp), ("Clarabel", "clarabel", _run_clarabel))


def solvers() -> dict:
    """name -> function(H, f, A, b) -> (z or None, seconds of the solver
    call), for the solvers installed (DAQP always is)."""
    import functools
    import importlib
    out = {}
    for name, module, run in SOLVERS:
        try:
            out[name] = functools.partial(run, importlib.import_module(module))
        except ImportError:
            continue
    return out


def compare_solvers(qps: list[tuple]) -> list[tuple]:
    """Per solver: median, p90, p99 ms of the call, share solved, the largest
    objective excess over DAQP's (relative) and the largest row violation."""
    runs = solvers()
    rows = []
    reference = []
    for H, f, A, b in qps:
        z, _ = runs["DAQP"](H, f, A, b)
        reference.append(None if z is None else 0.5 * z @ H @ z + f @ z)
    for name, run in runs.items():
        ms, solved, excess, worst = [], 0, 0.0, 0.0
        for (H, f, A, b), ref in zip(qps, reference):
            z, dt = run(H, f, A, b)
            ms.append(dt * 1e3)
            if z is None:
                continue
            solved += 1
            worst = max(worst, float((A @ z - b).max()) if len(b) else 0.0)
            if ref is not None:
                obj = 0.5 * z @ H @ z + f @ z
                excess = max(excess, (obj - ref) / max(1.0, abs(ref)))
        ms = np.array(ms)
        rows.append((name, np.median(ms), np.percentile(ms, 90), np.percentile(ms, 99),
                     solved / len(qps), excess, worst))
    return rows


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
    parser.add_argument("--qps", type=int, default=200, help="QPs in the solver comparison")
    parser.add_argument("--repeats", type=int, default=3,
                        help="solves per situation, of which the fastest counts")
    args = parser.parse_args()
    start_ref = reference_rates()
    print(f"{'path':>12} {'knots':>5} {'nbrs':>4} {'median ms':>9} {'p90 ms':>7} {'p99 ms':>7} "
          f"{'feasible':>8} {'vs SLSQP warm':>13}")
    cases = [(knots, neighbours, 100 * knots + neighbours)
             for knots in (4, 8) for neighbours in range(4)]
    for knots, neighbours, seed in cases:
        cold, warm, ok_c, ok_w = solve_times(knots, neighbours, args.instances, seed,
                                             args.repeats)
        safe, ok_s = safe_solve_times(knots, neighbours, args.instances, seed, args.repeats)
        for label, ms, ok in (("SLSQP cold", cold, ok_c), ("SLSQP warm", warm, ok_w),
                              ("safe QP", safe, ok_s)):
            ratio = np.median(warm) / np.median(ms)
            print(f"{label:>12} {knots:>5} {neighbours:>4} {np.median(ms):>9.2f} "
                  f"{np.percentile(ms, 90):>7.2f} {np.percentile(ms, 99):>7.2f} "
                  f"{ok:>8.1%} {ratio:>12.1f}x")
    print()
    # the QPs are kept in a second pass over the same situations, so that
    # copying them is not part of the times above
    with Recorder() as recorder:
        for knots, neighbours, seed in cases:
            safe_solve_times(knots, neighbours, args.instances, seed)
    qps = recorder.qps
    if len(qps) > args.qps:  # an even sample of them: OSQP and Clarabel are slow here
        qps = [qps[i] for i in np.linspace(0, len(qps) - 1, args.qps).astype(int)]
    print(f"QP solvers on {len(qps)} of the {len(recorder.qps)} QPs the safe path built above "
          "(the solver call alone):")
    print(f"{'solver':>9} {'median ms':>9} {'p90 ms':>7} {'p99 ms':>7} {'solved':>7} "
          f"{'obj. excess':>11} {'max violation':>13}")
    for name, med, p90, p99, solved, excess, worst in compare_solvers(qps):
        print(f"{name:>9} {med:>9.3f} {p90:>7.3f} {p99:>7.3f} {solved:>7.1%} {excess:>11.1e} "
              f"{worst:>13.1e}")
    print()
    print("scenario 1, whole simulation (world + metrics), best of 3:")
    for algorithm, seconds in scenario_1_wall_times().items():
        print(f"  {algorithm:<15} {seconds:.2f} s")
    print()
    print(reference_lines(start_ref, reference_rates()))


if __name__ == "__main__":
    main()
