"""Write the fault table of docs/faults.md from fresh runs.

    python docs/make_faults.py [--workers 2] [--resume] [--only faults-4]

Runs the sweeps scenarios/sweeps/faults-4.yaml (scenario 1, 3 seeds) and
faults-16.yaml (the 16-robot scenario, 5 seeds), both under `adaptive` with
uniform 1–20 ms delays, into runs/faults/NAME (emptied first unless
--resume), and replaces the table between the fault-table markers of
docs/faults.md (not with --only: a partial table would replace the whole).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import manet_sim  # before numpy: one BLAS thread
from manet_sim import sweep as sw
from manet_sim.scenario.sweep_file import load_sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = {"faults-4": "scenario 1 (4 robots)", "faults-16": "16 robots"}
START, END = "<!-- fault-table:start -->", "<!-- fault-table:end -->"


def label(params: dict, leader) -> str:
    if "radio.loss" in params:
        p = params["radio.loss"]
        copies = params.get("planner.plan_copies", 1)
        text = "no fault" if p == 0 else f"Bernoulli loss {p:.0%}"
        return text + (f", each PLAN sent {copies} times" if copies > 1 else "")
    if "radio.burst" in params:
        b = params["radio.burst"]
        mean = b["p_bad"] / (b["p_bad"] + b["p_good"])
        return (f"bursty loss (p_bad {b['p_bad']}, p_good {b['p_good']}: {mean:.0%} lost "
                f"in bursts of {1 / b['p_good']:.0f})")
    if "radio.jitter" in params:
        return f"exponential jitter, mean {params['radio.jitter']['mean'] * 1000:.0f} ms"
    if "events" in params:
        (ev,) = params["events"]
        who = ev["fail"]
        return (f"leader {who} fails at {ev['t']:g} s" if who == leader
                else f"robot {who} crashes at {ev['t']:g} s")
    return ", ".join(f"{k}={v}" for k, v in params.items())


def _mean(values, digits=2, unit=""):
    values = [v for v in values if v is not None]
    if not values:
        return "—"
    return f"{sum(values) / len(values):.{digits}f}{unit}"


def rows(records: list[dict], leader) -> list[str]:
    groups: dict[str, list[dict]] = {}
    for r in records:
        groups.setdefault(label(r["params"], leader), []).append(r)
    out = []
    for name, members in groups.items():
        ok = [r["summary"] for r in members if r["status"] == "ok"]
        n = len(ok)
        feasible = sum(s["feasible"] for s in ok)
        collided = sum(s["collisions"] > 0 for s in ok)
        sent = sum(s["messages_delivered"] + s["messages_lost"] for s in ok)
        lost = sum(s["messages_lost"] for s in ok)
        failed = sorted({str(i) for s in ok for i in s["robots_failed"]})
        out.append("| " + " | ".join([
            name,
            f"{feasible}/{n}",
            f"{collided}/{n}",
            _mean([s["travel_time_s"] for s in ok], unit=" s"),
            _mean([s["travel_time_survivors_s"] for s in ok], unit=" s") if failed else "same",
            _mean([s["comm_failure_pct"] for s in ok], 1, " %"),
            _mean([s["solver"]["stale_rounds"] for s in ok], 0),
            _mean([s["solver"]["failures"] for s in ok], 0),
            f"{lost / sent:.0%}" if sent else "—",
            _mean([s["min_distance_m"] for s in ok], 3, " m"),
        ]) + " |")
    return out


HEAD = ("| fault | feasible | collided | travel time | survivors' time | comm failure | "
        "stale rounds | failed rounds | lost | min distance |\n"
        "|---|---|---|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true", help="keep runs already in runs/faults/")
    ap.add_argument("--only", choices=sorted(SWEEPS), action="append")
    args = ap.parse_args()
    parts = []
    for name in args.only or SWEEPS:
        out = ROOT / "runs" / "faults" / name
        if out.exists() and not args.resume:
            shutil.rmtree(out)
        cmd = [sys.executable, "-m", "manet_sim", "sweep", str(ROOT / "scenarios" / "sweeps" /
                                                             f"{name}.yaml"),
               "--out", str(out), "--workers", str(args.workers)]
        print("$", " ".join(cmd[2:]), flush=True)
        subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
        spec = load_sweep(str(ROOT / "scenarios" / "sweeps" / f"{name}.yaml"))
        records = sw.in_sweep_order(sw.read_records(out), spec)
        base = manet_sim.load_scenario(spec.base)
        seeds = len({r["replicate"] for r in records})
        parts.append(f"**{SWEEPS[name]}**, `adaptive`, {seeds} seed{'s' if seeds > 1 else ''} "
                     f"per row (`scenarios/sweeps/{name}.yaml`):\n\n{HEAD}\n"
                     + "\n".join(rows(records, base.leader)))
    table = "\n\n".join(parts)
    page = ROOT / "docs" / "faults.md"
    text = page.read_text(encoding="utf-8")
    if START in text and END in text and not args.only:
        head, rest = text.split(START, 1)
        _, tail = rest.split(END, 1)
        page.write_text(f"{head}{START}\n{table}\n{END}{tail}", encoding="utf-8")
        print("docs/faults.md: fault table updated")
    print(table)


if __name__ == "__main__":
    main()
