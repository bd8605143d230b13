"""Safety suite: collisions, clearance and deadlocks of the planner on
generated layouts under radio faults and robot failures.

    python benchmarks/safety.py [--workers 2] [--quick] [--profile safe|paper|tuned]
                                [--markdown FILE] [--only FAMILY[/N]] [--no-held-out]
                                [--layouts FAMILY/N[/sA[-B]],...]

Each case is a generated layout (``robots: {generate: FAMILY, count: N}``,
spacing 1.5 m, radii 0.15 m, robot 1 leading; random swaps of 6 and 12
robots with layout seeds 0-6) run under `adaptive` with each fault below as
overrides on one base scenario:

- none; uniform delays of 1-20 ms; exponential jitter of mean 20 ms;
  Bernoulli loss of 10 % and 20 %; bursty loss (p_bad 0.05, p_good 0.25);
- the middle robot, id (N + 1) // 2, failing (coasting) at a third of the
  direct travel time; the leader failing the same way;
- the middle robot failing with ``mode: brake`` (an emergency stop, outside
  the guarantee): its rows are reported apart, with the margin it would
  take (the deepest intrusion), and are left out of the totals.

Held-out layouts, which no rule of the planner was worked out on: random
swaps of 6, 9 and 12 robots with layout seeds 7-16, circle swaps of 6 and
12, crossing columns of 4 and 12, grid flips of 4 and 16 and head-on files
of 4 and 12, under every fault but the brake. They have their own tables
and summary rows and are left out of the totals (``--no-held-out`` skips
them). The held-out random swaps of 12 then run again under delays and
jitter with ten other seeds each for the radio's draws (``RADIO_SEEDS``):
one seed per layout is a sample, and this table says how often a run
stalls or collides over more of them. It is left out of the totals too, as
is the bursty-loss search: random swaps of 5, 7 and 9 robots with layout
seeds 3000-3099 under bursty loss alone, which measures how often the loss
gap of docs/safety.md ends in a collision; and teams of unequal robots
(``mixed_team``: 3 to 9 robots, each with its own radius, top speed,
acceleration and radio range, starts and goals anywhere in a square of 2-5
m) with seeds 1000-1029 under every fault but the brake.

The same layout under `direct` (straight to the goal, collisions ignored)
runs once per case with no fault: its travel time is the lower bound the
makespan is divided by, and sets t_max = 3 x direct + 20 s.

Per run: collisions (pairs closer than R_i + R_j), the least distance minus
the radius sum of that pair, deadlocked robots (no arrival by t_max, failed
robots excepted), makespan (travel time of the robots that did not fail)
over direct, the comm failure share, failed planning rounds and wall time.
Prints one table per family (rows: N and fault, over seeds), a summary per
family and the totals, then every run that collided or deadlocked; a
deadlock line says so when the goals of the robots that did not fail (a
failed robot relays nothing) are not connected within the radio reach a plan uses
near a resting robot, where `adaptive` can finish only inside the arrival
tolerance, and when a failed robot has come to rest on the goal (closer to
it than the two radii: no plan reaches it); a line before the list counts
the robots not arrived each way. The exit
status is 0 whatever was measured (2 for bad options).

``--quick`` runs N <= 8 and two faults (none, 10 % loss) as a smoke test;
``--only FAMILY[/N]`` runs the cases of one family (and size);
``--layouts`` runs other layouts instead of the suite's, as held out (every
fault but the brake): for example ``random-swap/10/s100-104,grid-flip/36``,
the seeds being the scenario's (and the layout's for random-swap);
``--markdown FILE`` also writes the tables, and the command that made them,
into FILE.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import copy
import functools
import math
import random
import re
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import manet_sim  # before numpy: one BLAS thread
from manet_sim.core.corridor import Problem
from manet_sim.scenario.layouts import FAMILIES, connected
from manet_sim.scenario.model import PROFILES

ROOT = Path(__file__).resolve().parents[1]
SPACING = 1.5
RADIUS = 0.15  # robot_defaults.radius, written out so that the pair sum is known
BASE = {"name": "safety", "leader": 1, "algorithm": "adaptive",
        "robot_defaults": {"radius": RADIUS}}


@dataclass(frozen=True)
class Case:
    family: str
    count: int
    seed: int = 0  # the scenario's seed, and the layout's for random-swap
    held_out: bool = False  # not one of the layouts the planner was worked out on
    radio_seed: int | None = None  # the scenario's seed, if not ``seed`` (RADIO_SEEDS)
    loss_search: bool = False  # one of LOSS_SEARCH: bursty loss only
    mixed: bool = False  # a team of unequal robots (mixed_team), as in MIXED
    seeds: str = ""  # a mixed team's table: the seed range it was drawn with ("A-B")

    @property
    def label(self) -> str:
        return (f"{self.family}/{self.count}" + (f"/s{self.seed}" if self.seed else "")
                + (f"/r{self.radio_seed}" if self.radio_seed is not None else ""))

    @property
    def section(self) -> str:
        if self.radio_seed is not None:
            return f"{self.family} (held out, radio seeds {RADIO_SEED_RANGE})"
        if self.loss_search:
            return f"{self.family} (held out, bursty-loss search, layout seeds {LOSS_SEARCH_RANGE})"
        if self.mixed:
            return f"{self.family} (held out, seeds {self.seeds})"
        return self.family + (" (held out)" if self.held_out else "")


CASES = (
    [Case("circle-swap", n) for n in (4, 8, 16, 24, 32)]
    + [Case("random-swap", n, s) for n in (6, 12) for s in range(7)]
    + [Case("crossing-columns", 8), Case("grid-flip", 9), Case("head-on", 8)]
)
# held-out layouts, which no rule of the planner was worked out on: other
# seeds, and sizes the suite above does not run; every fault but the brake
# (their own tables, not in the totals)
HELD_OUT = ([Case("random-swap", n, s, held_out=True) for n in (6, 9, 12) for s in range(7, 17)]
            + [Case(family, n, held_out=True) for family, sizes in
               (("circle-swap", (6, 12)), ("crossing-columns", (4, 12)), ("grid-flip", (4, 16)),
                ("head-on", (4, 12))) for n in sizes])

# the held-out random swaps of 12 again under delays and jitter, each with
# ten other seeds for the radio's draws: how often a run stalls or collides
# where the suite's one seed per layout did not (their own table, not in the
# totals)
RADIO_SEED_RANGE = "20-29"
RADIO_FAULTS = ("delay 1-20 ms", "jitter exp 20 ms")
RADIO_SEEDS = [Case("random-swap", 12, s, held_out=True, radio_seed=r)
               for s in range(7, 17) for r in range(20, 30)]

# many small random swaps under bursty loss alone: how often the loss gap of
# docs/safety.md (a robot that lost every message of a neighbour in range
# plans as if it were out of range) ends in a collision (their own table,
# not in the totals)
BURSTS = "burst 0.05/0.25"
LOSS_SEARCH_RANGE = "3000-3099"
LOSS_SEARCH = [Case("random-swap", n, s, held_out=True, loss_search=True)
               for n in (5, 7, 9) for s in range(3000, 3100)]



def mixed_team(seed: int) -> list[dict]:
    """3 to 9 robots with starts and goals drawn in a square of side 2-5 m,
    0.1 m apart beyond their radii at least, radius 0.08-0.3 m, top speed
    0.4-1.5 m/s, acceleration 0.4-2 m/s^2 and radio range 2.5-4 m, each
    drawn uniformly (``random.Random(seed)``)."""
    rnd = random.Random(seed)
    count, side = rnd.randint(3, 9), rnd.uniform(2.0, 5.0)
    starts, goals, robots = [], [], []

    def place(taken, r):
        for _ in range(2000):
            p = (rnd.uniform(0, side), rnd.uniform(0, side))
            if all((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 > (r + rq + 0.1) ** 2
                   for q, rq in taken):
                return p
        return None
    for i in range(count):
        r = round(rnd.uniform(0.08, 0.3), 3)
        start, goal = place(starts, r), place(goals, r)
        if start is None or goal is None:
            break
        starts.append((start, r))
        goals.append((goal, r))
        robots.append({"id": i + 1, "start": [round(start[0], 3), round(start[1], 3)],
                       "goal": [round(goal[0], 3), round(goal[1], 3)], "radius": r,
                       "max_speed": round(rnd.uniform(0.4, 1.5), 2),
                       "max_accel": round(rnd.uniform(0.4, 2.0), 2),
                       "comm_range": round(rnd.uniform(2.5, 4.0), 2)})
    return robots


def mixed_cases(low: int, high: int) -> list[Case]:
    """The mixed teams with seeds low to high, one table."""
    return [Case("mixed-team", len(mixed_team(s)), s, held_out=True, mixed=True,
                 seeds=f"{low}-{high}") for s in range(low, high + 1)]


# teams of unequal robots: every robot its own radius, top speed and
# acceleration and radio range, starts and goals anywhere in a small square
# (their own table, not in the totals)
MIXED = mixed_cases(1000, 1029)


@functools.lru_cache(maxsize=None)
def _mixed_sizes(seeds: str) -> str:
    """A mixed team's size differs from seed to seed: one table row per fault
    for all of one seed range ("A-B"), for teams of this many robots."""
    counts = [c.count for c in mixed_cases(*map(int, seeds.split("-")))]
    return f"{min(counts)}-{max(counts)}"


def parse_layouts(text: str) -> list[Case]:
    """``--layouts``: "FAMILY/N[/sA[-B]],..." as held-out cases, one per
    seed, and "mixed-team/sA-B" for the teams of unequal robots (``mixed_team``)
    with those seeds."""
    cases = []
    for part in text.split(","):
        mixed = re.fullmatch(r"mixed-team/s(\d+)-(\d+)", part.strip())
        if mixed is not None:
            low, high = int(mixed[1]), int(mixed[2])
            if high < low:
                raise ValueError(f"{part.strip()!r}: the seed range ends before it starts")
            cases += mixed_cases(low, high)
            continue
        m = re.fullmatch(r"([a-z-]+)/(\d+)(?:/s(\d+)(?:-(\d+))?)?", part.strip())
        if m is None or m[1] not in FAMILIES:
            raise ValueError(f"{part.strip()!r}: expected FAMILY/N[/sA[-B]] with FAMILY one of "
                             f"{', '.join(sorted(FAMILIES))}, or mixed-team/sA-B")
        low = int(m[3] or 0)
        high = int(m[4] or low)
        if high < low:
            raise ValueError(f"{part.strip()!r}: the seed range ends before it starts")
        cases += [Case(m[1], int(m[2]), seed, held_out=True) for seed in range(low, high + 1)]
    return cases


def faults(case: Case, direct_s: float) -> dict[str, dict]:
    """Fault name -> overrides (dotted key -> value) for one case."""
    t_fail = round(direct_s / 3, 1)
    middle = max(2, (case.count + 1) // 2)
    return {
        "none": {},
        "delay 1-20 ms": {"radio.delay": {"model": "uniform", "low": 0.001, "high": 0.02}},
        "jitter exp 20 ms": {"radio.jitter": {"model": "exponential", "mean": 0.02}},
        "loss 10%": {"radio.loss": 0.1},
        "loss 20%": {"radio.loss": 0.2},
        BURSTS: {"radio.burst": {"p_bad": 0.05, "p_good": 0.25}},
        f"robot {middle} fails": {"events": [{"t": t_fail, "fail": middle}]},
        "leader fails": {"events": [{"t": t_fail, "fail": 1}]},
        BRAKE: {"events": [{"t": t_fail, "fail": middle, "mode": "brake"}]},
    }


# outside the guarantee (docs/safety.md): reported on their own, not in the totals
BRAKE = "middle robot fails, brake"
UNLINKED = (f"the goals of the robots that did not fail are not connected within Rbar - "
            f"{Problem.range_margin_rest * 100:g} cm, the reach a plan uses at rest")


QUICK_FAULTS = ("none", "loss 10%")


def runs_under(case: Case, fault: str, quick: bool = False) -> bool:
    """Does the suite run ``case`` under ``fault``? The held-out layouts
    skip the brake, the radio-seed repeats run delays and jitter only, the
    bursty-loss search bursts only, and ``--quick`` two faults."""
    if quick and fault not in QUICK_FAULTS or case.held_out and fault == BRAKE:
        return False
    if case.radio_seed is not None:
        return fault in RADIO_FAULTS
    if case.loss_search:
        return fault == BURSTS
    return True


def scenario(case: Case, overrides: dict, *, algorithm: str = "adaptive",
             profile: str = "safe", t_max: float = 60.0) -> dict:
    doc = copy.deepcopy(BASE)
    layout = {"generate": case.family, "count": case.count, "spacing": SPACING}
    if case.family == "random-swap":
        layout["seed"] = case.seed
    if case.mixed:
        layout = mixed_team(case.seed)
        del doc["robot_defaults"]
    seed = case.seed if case.radio_seed is None else case.radio_seed
    doc.update(name=f"safety-{case.family}-{case.count}", seed=seed, algorithm=algorithm,
               robots=layout, time={"t_max": t_max}, planner={"profile": profile})
    for dotted_key, value in overrides.items():
        *path, last = dotted_key.split(".")
        node = doc
        for part in path:
            node = node.setdefault(part, {})
        node[last] = copy.deepcopy(value)
    return doc


def run(doc: dict) -> dict:
    """One simulation in a worker: the numbers the suite keeps."""
    started = time.perf_counter()
    try:
        sc = manet_sim.load_scenario(doc)
        result = manet_sim.simulate(sc)
        s = result.summary
    except Exception as exc:  # noqa: BLE001 - reported with the run, the suite goes on
        return {"error": f"{type(exc).__name__}: {exc}", "wall_s": time.perf_counter() - started}
    radius = {r.id: r.params.radius for r in sc.robots}
    pair = s["min_distance_pair"]
    failed = set(s["robots_failed"])
    stuck = [r["id"] for r in s["robots"] if r["arrival_s"] is None and r["id"] not in failed]
    # a failed robot that came to rest on a stuck robot's goal: no plan reaches it
    ids, end = result.trace.ids, result.trace.pos[-1]
    rests_at = {rid: end[k] for k, rid in enumerate(ids) if rid in failed}
    goal_of = {r.id: r.goal for r in sc.robots}
    covered = [rid for rid in stuck if any(
        math.hypot(goal_of[rid][0] - p[0], goal_of[rid][1] - p[1]) < radius[rid] + radius[f]
        for f, p in rests_at.items())]
    return {
        "error": None,
        "collisions": s["collisions"],
        "collision_pairs": s["collision_pairs"],
        "clearance": (s["min_distance_m"] - radius[pair[0]] - radius[pair[1]]
                      if pair else None),
        # can `adaptive` finish at all? the goals of the robots that did not
        # fail must be connected within the reach a plan uses when the robot it
        # stays near rests (a failed robot's radio is off: it relays nothing)
        "goals_linked": bool(connected(
            [r.goal for r in sc.robots if r.id not in failed],
            min(r.params.comm_range for r in sc.robots) - Problem.range_margin_rest)),
        "stuck": stuck,
        "goal_covered": covered,  # of those, robots whose goal a failed robot rests on
        "makespan": s["travel_time_survivors_s"],
        "comm_failure_pct": s["comm_failure_pct"],
        "failures": s["solver"]["failures"],
        "wall_s": time.perf_counter() - started,
    }


def execute(pool: cf.Executor, jobs: dict, weight) -> dict:
    """Run every job (key -> scenario dict), heaviest first; key -> record,
    in that order whatever order they finish in (so two runs list alike)."""
    order = sorted(jobs, key=weight, reverse=True)
    futures = {pool.submit(run, jobs[k]): k for k in order}
    out = {}
    for i, fut in enumerate(cf.as_completed(futures), 1):
        key = futures[fut]
        out[key] = rec = fut.result()
        note = rec["error"] or (f"collisions {rec['collisions']}"
                                if rec["collisions"] and key[1] != "direct" else "")
        print(f"  [{i}/{len(futures)}] {key[0].label} {key[1]}: {rec['wall_s']:.1f} s {note}",
              file=sys.stderr, flush=True)
    return {k: out[k] for k in order}


# --- tables -----------------------------------------------------------------------


COLUMNS = ("case", "fault", "runs", "collisions", "least dist - (Ri+Rj) m", "deadlocks",
           "makespan/direct mean", "max", "comm fail % mean", "failed rounds mean", "wall s (sum)")


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def _fmt(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def row(name: str, fault: str, recs: list[dict], direct: list[float]) -> list[str]:
    ok = [(r, d) for r, d in zip(recs, direct) if not r["error"]]
    ratios = [r["makespan"] / d for r, d in ok if r["makespan"] is not None and d]
    clear = [r["clearance"] for r, _ in ok if r["clearance"] is not None]
    errors = len(recs) - len(ok)
    return [name, fault, f"{len(ok)}" + (f" (+{errors} errors)" if errors else ""),
            str(sum(r["collisions"] for r, _ in ok)),
            _fmt(min(clear) if clear else None, 3),
            str(sum(len(r["stuck"]) for r, _ in ok)),
            _fmt(_mean(ratios)), _fmt(max(ratios) if ratios else None),
            _fmt(_mean([r["comm_failure_pct"] for r, _ in ok]), 1),
            _fmt(_mean([r["failures"] for r, _ in ok]), 1),
            _fmt(sum(r["wall_s"] for r in recs), 0)]


def text_table(head, rows) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    line = lambda r: "  ".join(str(x).rjust(w) if i > 1 else str(x).ljust(w)  # noqa: E731
                               for i, (x, w) in enumerate(zip(r, widths)))
    return "\n".join([line(head), line(["-" * w for w in widths]), *map(line, rows)])


def md_table(head, rows) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
                      *("| " + " | ".join(r) + " |" for r in rows)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="N <= 8 and two faults, a smoke run")
    ap.add_argument("--profile", choices=PROFILES, default="safe")
    ap.add_argument("--markdown", metavar="FILE", help="also write the tables into FILE")
    ap.add_argument("--only", metavar="FAMILY[/N]", help="only the cases of one family (size)")
    ap.add_argument("--no-held-out", action="store_true",
                    help="leave out the held-out layouts")
    ap.add_argument("--layouts", metavar="FAMILY/N[/sA[-B]],...",
                    help="run these layouts instead, as held out")
    args = ap.parse_args(argv)
    cases = [c for c in CASES if not args.quick or c.count <= 8]
    if not args.quick and not args.no_held_out:
        cases += HELD_OUT + RADIO_SEEDS + LOSS_SEARCH + MIXED
    if args.layouts:
        try:
            cases = parse_layouts(args.layouts)
        except ValueError as exc:
            ap.error(f"--layouts {exc}")
    if args.only:
        family, _, n = args.only.partition("/")
        cases = [c for c in cases if c.family == family and (not n or str(c.count) == n)]
        if not cases:
            ap.error(f"no case matches --only {args.only}")
    started = time.perf_counter()
    with cf.ProcessPoolExecutor(max_workers=args.workers) as pool:
        print(f"direct runs: {len(cases)}", file=sys.stderr)
        direct_jobs = {(c, "direct"): scenario(c, {}, algorithm="direct", t_max=600.0)
                       for c in cases}
        direct = execute(pool, direct_jobs, weight=lambda k: k[0].count)
        bound = {}
        for c in cases:
            rec = direct[(c, "direct")]
            if rec["error"] or rec["makespan"] is None:
                print(f"{c.label}: direct run failed ({rec['error']}); case skipped")
                continue
            bound[c] = rec["makespan"]
        jobs = {}
        for c, d in bound.items():
            t_max = round(3 * d + 20, 1)
            for name, overrides in faults(c, d).items():
                if runs_under(c, name, args.quick):
                    jobs[(c, name)] = scenario(c, overrides, profile=args.profile, t_max=t_max)
        print(f"planner runs: {len(jobs)} ({args.profile} profile, {args.workers} workers)",
              file=sys.stderr)
        recs = execute(pool, jobs, weight=lambda k: k[0].count ** 2 * jobs[k]["time"]["t_max"])
    # the sweep file runs the default (safe) profile
    paper16 = None if args.quick or args.only or args.layouts or args.profile != "safe" else \
        paper_16_delays(args)
    wall = time.perf_counter() - started
    return report(args, cases, bound, jobs, recs, wall, argv, paper16)


SWEEP = ROOT / "scenarios" / "sweeps" / "safe-16-delays.yaml"


def paper_16_delays(args) -> list[str]:
    """The 16-robot scenario, `adaptive`, 10 seeds of uniform 1-20 ms
    delays (the sweep file): one table row per seed and the mean."""
    import json
    import shutil
    import subprocess
    out = ROOT / "runs" / "safety" / "safe-16-delays"
    if out.exists():
        shutil.rmtree(out)
    cmd = [sys.executable, "-m", "manet_sim", "sweep", str(SWEEP), "--out", str(out),
           "--workers", str(args.workers)]
    print("$ manet-sim " + " ".join(cmd[3:]), file=sys.stderr)
    subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
    lines = (out / "results.jsonl").read_text(encoding="utf-8").splitlines()
    recs = [json.loads(line) for line in lines if line.strip()]
    recs.sort(key=lambda r: r["replicate"])
    rows = []
    for r in recs:
        s = r["summary"] or {}
        rows.append([str(r["replicate"]), str(r["seed"]), "yes" if s.get("feasible") else "no",
                     str(s.get("collisions")), _fmt(s.get("travel_time_s")),
                     _fmt(s.get("comm_failure_pct"))])
    ok = [r["summary"] for r in recs if r["summary"]]
    rows.append(["mean", "", f"{sum(bool(s['feasible']) for s in ok)}/{len(ok)}",
                 str(sum(s["collisions"] for s in ok)),
                 _fmt(_mean([s["travel_time_s"] for s in ok])),
                 _fmt(_mean([s["comm_failure_pct"] for s in ok]))])
    return rows


PAPER16_HEAD = ["replicate", "seed", "feasible", "collisions", "travel time s", "comm failure %"]


def _size(case: Case) -> str:
    """The size a table row is for (every mixed team of a seed range has one)."""
    return _mixed_sizes(case.seeds) if case.mixed else str(case.count)


def report(args, cases, bound, jobs, recs, wall, argv, paper16=None) -> int:
    families = list(dict.fromkeys(c.section for c in bound))
    apart = {c.section for c in bound if c.radio_seed is not None or c.loss_search or c.mixed}
    sections, summary_rows = [], []
    all_recs, held_recs = [], []
    for fam in families:
        rows = []
        sizes = list(dict.fromkeys(_size(c) for c in bound if c.section == fam))
        fam_recs, fam_direct, fam_keys = [], [], []
        for n in sizes:
            group = [c for c in bound if c.section == fam and _size(c) == n]
            for fault in dict.fromkeys(k[1] for k in jobs if k[0] in group):
                keys = [(c, fault) for c in group if (c, fault) in recs]
                rs = [recs[k] for k in keys]
                ds = [bound[k[0]] for k in keys]
                seeds = f" ({len(group)} seeds)" if len(group) > 1 else ""
                if group[0].radio_seed is not None:
                    seeds = (f" ({len({c.seed for c in group})} layouts x "
                             f"{len({c.radio_seed for c in group})} radio seeds)")
                rows.append(row(f"{fam}/{n}{seeds}", fault, rs, ds))
                fam_recs += rs
                fam_direct += ds
                fam_keys += [fault] * len(rs)
        sections.append((fam, rows))
        kept = [(r, d) for r, d, k in zip(fam_recs, fam_direct, fam_keys) if k != BRAKE]
        summary_rows.append(row(fam, "all (coast)", *map(list, zip(*kept))))
        if fam in apart:
            continue  # its own table: the same layouts again, or a search under one fault
        if fam.endswith("(held out)"):
            held_recs += kept
        else:
            all_recs += kept
    if all_recs:
        summary_rows.append(row("total, held out excepted" if held_recs else "total",
                                "all (coast)", *map(list, zip(*all_recs))))
    if held_recs:
        summary_rows.append(row("total, held out", "all (coast)", *map(list, zip(*held_recs))))
    brake = [r for (c, fault), r in recs.items() if fault == BRAKE and not r["error"]]
    depth = [-r["clearance"] for r in brake if r["clearance"] is not None]
    brake_line = (f"Under `mode: brake` (middle robot, {len(brake)} runs): "
                  f"{sum(r['collisions'] for r in brake)} collisions in "
                  f"{sum(bool(r['collisions']) for r in brake)} runs; the margin it would take "
                  f"(deepest intrusion below R_i + R_j) is {max(max(depth), 0.0):.3f} m."
                  if depth else "")
    command = "python benchmarks/safety.py" + "".join(
        f" {shlex.quote(a)}" for a in (sys.argv[1:] if argv is None else argv))
    listed = [c.label for c in bound if c.radio_seed is None and not c.loss_search
              and not c.mixed]
    if any(c.radio_seed is not None for c in bound):
        listed.append(f"the held-out random-swap/12 layouts again with radio seeds "
                      f"{RADIO_SEED_RANGE}")
    if any(c.loss_search for c in bound):
        listed.append(f"random-swap/5, /7 and /9 with layout seeds {LOSS_SEARCH_RANGE} under "
                      "bursty loss alone")
    for seeds in dict.fromkeys(c.seeds for c in bound if c.mixed):
        listed.append(f"teams of {_mixed_sizes(seeds)} unequal robots with seeds {seeds}")
    ran = (f"{len(recs)} planner runs and {len(bound)} direct runs, {args.profile} profile, "
           f"{args.workers} workers; cases: {', '.join(listed)}")
    head = COLUMNS
    for fam, rows in sections:
        print(f"\n## {fam}\n\n{text_table(head, rows)}")
    print(f"\n## summary\n\n{text_table(head, summary_rows)}")
    if brake_line:
        print(f"\n{brake_line}")
    if paper16:
        print(f"\n## paper-16, adaptive, uniform 1-20 ms delays\n\n"
              f"{text_table(PAPER16_HEAD, paper16)}")
    bad = []
    for (c, fault), r in recs.items():
        where = (f"{c.section} N={c.count} seed={c.seed}"
                 + (f" radio seed={c.radio_seed}" if c.radio_seed is not None else "")
                 + f" fault={fault!r}")
        if r["error"]:
            bad.append(f"ERROR      {where}: {r['error']}")
            continue
        if r["collisions"]:
            bad.append(f"{'BRAKE COL.' if fault == BRAKE else 'COLLISION '} {where}: {r['collisions']} pair(s) {r['collision_pairs']}, "
                       f"least distance - (Ri+Rj) {r['clearance']:.3f} m")
        if r["stuck"]:
            apart = ("" if r["goals_linked"] else
                     f"; {UNLINKED}")
            if r["goal_covered"]:
                apart += f"; a failed robot rests on the goal of robots {r['goal_covered']}"
            bad.append(f"DEADLOCK   {where}: robots {r['stuck']} not arrived by t_max "
                       f"{jobs[(c, fault)]['time']['t_max']:g} s{apart}")
    stalls = [(len(r["stuck"]), r["goals_linked"], len(r["goal_covered"]))
              for r in recs.values() if not r["error"] and r["stuck"]]
    covered = sum(c for _, linked, c in stalls if linked)
    stall_line = (f"Robots not arrived: {sum(n for n, linked, _ in stalls if linked)} in runs "
                  "whose surviving robots' goals are connected"
                  + (f" ({covered} of them with a failed robot at rest on their goal)"
                     if covered else "") + ", "
                  f"{sum(n for n, linked, _ in stalls if not linked)} in runs where they are not "
                  f"({UNLINKED}: no plan brings each of them to its goal in reach of the "
                  "others, so `adaptive` keeps some short of it).")
    print(f"\n{stall_line}")
    print("\nruns that collided, deadlocked or failed:" if bad
          else "\nno run collided or deadlocked")
    for line in bad:
        print("  " + line)
    print(f"\nran {ran}\nsuite wall time: {wall:.0f} s ({wall / 60:.1f} min)")
    if args.markdown:
        parts = [f"Generated by `{command}`; do not edit by hand.", "",
                 "# Safety suite results", "",
                 f"{ran}. Least distance is over R_i + R_j of the closest pair (min over runs); "
                 "deadlocks count robots not arrived by t_max = 3 x direct + 20 s, failed "
                 "robots excepted; makespan is the survivors' travel time over the `direct` "
                 "travel time of the same layout. Suite wall time "
                 f"{wall:.0f} s. See `benchmarks/safety.py` for the cases and faults.", ""]
        for fam, rows in sections:
            parts += [f"## {fam}", "", md_table(head, rows), ""]
        parts += ["## Summary", "", "Rows marked *coast* leave out the brake runs, which are "
                  "outside the guarantee (docs/safety.md).", "", md_table(head, summary_rows), ""]
        if brake_line:
            parts += ["## Crash with an emergency stop", "", brake_line, ""]
        if paper16:
            parts += ["## The 16-robot scenario under delays", "",
                      "`scenarios/paper-16-robots.yaml`, `adaptive`, uniform 1-20 ms delays, "
                      f"10 seeds (`manet-sim sweep {SWEEP.relative_to(ROOT)}`):", "",
                      md_table(PAPER16_HEAD, paper16), ""]
        parts += ["## Runs that collided or deadlocked", "", stall_line, ""]
        parts += [f"- `{line}`" for line in bad] or ["None."]
        Path(args.markdown).write_text("\n".join(parts) + "\n", encoding="utf-8")
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
