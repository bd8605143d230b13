"""Write docs/additions.md from fresh runs: what each of our additions to the
paper's planner is for, and what switching it off changes.

    python docs/make_additions.py                  # writes docs/additions.md
    python docs/make_additions.py --out /tmp/a.md

The "tuned" planner is `planner.profile: paper` (Algorithms 3-4 as written)
with every addition on: the default planner before the `safe` profile. Each
addition is switched off alone (a number set to 0, a switch to false) on the
paper's two scenarios under `adaptive`, next to the tuned planner, the plain
`paper` profile and the `safe` profile. A second table runs the paper's two
other planners, collision-only and fixed-topology, under the three planners.
Every run is independent; they go on two processes.
"""

from __future__ import annotations

import argparse
import dataclasses
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import manet_sim  # before numpy: one BLAS thread
from manet_sim.scenario.model import PROFILE_DEFAULTS, BurstLoss, PlannerConfig
from manet_sim.scenario.sweep_file import load_sweep

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "python docs/make_additions.py"
WORKERS = 2  # the machine's cores are shared
SCENARIOS = {"paper-4-robots": "scenario 1 (4 robots)", "paper-16-robots": "scenario 2 (16 robots)"}
OTHER_ALGORITHMS = ("collision-only", "fixed-topology")
REFERENCES = ("paper", "tuned", "safe")  # the planners the second table compares

# The tuned planner: the `paper` profile with the additions that profile `tuned` turns on.
TUNED = {k: v for k, v in PROFILE_DEFAULTS["tuned"].items() if v != PROFILE_DEFAULTS["paper"][k]}
# Off in the tuned planner; its row switches it on, at the weight the courtesy
# sweep compares with 0.
COURTESY = "courtesy_weight"
COURTESY_SWEEP = ROOT / "scenarios" / "sweeps" / "courtesy.yaml"
# The `safe` profile's own rules (docs/safety.md, Liveness and Links under
# loss): each switched off alone in `safe`.
SAFE_RULES = ("right_hand", "keep_reach", "lane", "follow_share", "search", "detour",
              "relax_fade", "last_access_unlinked")
# a key whose off value is not 0: the value that leaves the behaviour out
OFF = {"relax_fade": 1.0}
# The rules of Links under loss matter only under loss: each switched off alone in
# `safe`, on the two scenarios under loss, over seeds of their own.
LOSS_RULES = ("relax_fade", "last_access_unlinked")
LOSS_SEEDS = range(1, 11)
LOSS_CASES = {  # label -> (scenario, radio fields)
    "S1, bursts": ("paper-4-robots", {"burst": BurstLoss(p_bad=0.05, p_good=0.25)}),
    "S2, 10 % loss": ("paper-16-robots", {"loss": 0.1}),
    "S2, bursts": ("paper-16-robots", {"burst": BurstLoss(p_bad=0.05, p_good=0.25)}),
}


def courtesy_on() -> float:
    """The largest courtesy weight the courtesy sweep runs."""
    sweep = load_sweep(str(COURTESY_SWEEP))
    return max(run.params.get(f"planner.{COURTESY}", 0.0) for run in sweep.runs)


def off(name: str, value):
    """The value that switches an addition off: 0 or false, or what OFF says."""
    return OFF.get(name, type(value)(0))


def planners() -> dict[str, tuple[str, dict]]:
    """Every planner of the page by label: (profile, every profile-dependent key)."""
    tuned = {**PROFILE_DEFAULTS["paper"], **TUNED, COURTESY: 0.0}
    out = {"tuned": ("paper", tuned)}
    for name in TUNED:
        out[f"without {name}"] = ("paper", {**tuned, name: off(name, TUNED[name])})
    out[f"with {COURTESY}"] = ("paper", {**tuned, COURTESY: courtesy_on()})
    out["paper"] = ("paper", {**PROFILE_DEFAULTS["paper"], COURTESY: 0.0})
    out["safe"] = ("safe", {**PROFILE_DEFAULTS["safe"], COURTESY: 0.0})
    safe = PROFILE_DEFAULTS["safe"]
    for name in SAFE_RULES:
        out[f"safe without {name}"] = ("safe", {**safe, COURTESY: 0.0,
                                                name: off(name, safe[name])})
    return out


def purpose(name: str) -> str:
    """What a planner key is for, from its doc in scenario/model.py, without
    the list of profile defaults that the doc carries."""
    doc = next(f for f in dataclasses.fields(PlannerConfig) if f.name == name).metadata["doc"]
    return doc.split(" (default by planner.profile", 1)[0].replace("|", "\\|")


def run(job: tuple) -> dict:
    """One simulation: a scenario file under an algorithm and a planner, and
    optionally a seed and radio fields of its own (``radio.loss`` or
    ``radio.burst``). A run that raises comes back as its exception's type."""
    scenario_name, algorithm, profile, values, *extra = job
    try:
        base = manet_sim.load_scenario(ROOT / "scenarios" / f"{scenario_name}.yaml")
        planner = dataclasses.replace(base.planner, profile=profile, **values)
        scenario = dataclasses.replace(base, planner=planner, algorithm=algorithm)
        if extra:
            seed, radio = extra
            scenario = dataclasses.replace(scenario, seed=seed,
                                           radio=dataclasses.replace(scenario.radio, **radio))
        s = manet_sim.simulate(scenario).summary
    except Exception as e:  # noqa: BLE001 - shown on the page as "error"
        return {"error": type(e).__name__}
    return {"feasible": s["feasible"], "travel": s["travel_time_s"], "comm": s["comm_failure_pct"],
            "collisions": s["collisions"], "limits": s["limits_exceeded"],
            "fingerprint": s["fingerprint"],
            "not_arrived": [r["id"] for r in s["robots"] if r["arrival_s"] is None]}


def run_all(jobs: dict[tuple, tuple]) -> dict[tuple, dict]:
    results = {}
    with ProcessPoolExecutor(max_workers=WORKERS) as pool:
        futures = {pool.submit(run, job): label for label, job in jobs.items()}
        for done, future in enumerate(as_completed(futures), 1):
            label = futures[future]
            try:
                r = future.result()
            except Exception as e:  # noqa: BLE001 - a broken worker, say
                r = {"error": type(e).__name__}
            results[label] = r
            print(f"[{done}/{len(jobs)}] {' · '.join(label)}: {brief(r)}", flush=True)
    return results


def brief(r: dict) -> str:
    if "error" in r:
        return f"error ({r['error']})"
    return (f"feasible {r['feasible']}, travel {_num(r['travel'], ' s')}, "
            f"comm {_num(r['comm'], ' %', 1)}, collisions {r['collisions']}")


def _num(x, unit="", digits=2) -> str:
    return "—" if x is None else f"{x:.{digits}f}{unit}"


def _ids(ids) -> str:
    return ("robot " if len(ids) == 1 else "robots ") + ", ".join(map(str, ids))


def feasible_cell(r: dict) -> str:
    if r["feasible"]:
        return "yes"
    why = []
    if r["not_arrived"]:
        why.append(f"{_ids(r['not_arrived'])} not arrived" if len(r["not_arrived"]) <= 3
                   else f"{len(r['not_arrived'])} robots not arrived")
    if r["limits"]:
        why.append(f"limits exceeded by {_ids(r['limits'])}")
    return "no" + (f" ({'; '.join(why)})" if why else "")


def cells(r: dict, reference: dict | None = None) -> list[str]:
    """feasible, travel time, comm failure, collisions; travel time with its
    difference from the reference run when both have one."""
    if "error" in r:
        return [f"error ({r['error']})", "", "", ""]
    travel = _num(r["travel"], " s")
    if (reference and reference is not r and "error" not in reference
            and r["travel"] is not None and reference["travel"] is not None):
        travel += f" ({r['travel'] - reference['travel']:+.2f})"
    return [feasible_cell(r), travel, _num(r["comm"], " %", 1), str(r["collisions"])]


def header(first: list[str]) -> list[str]:
    columns = first + [f"{short} {what}" for short in ("S1", "S2")
                       for what in ("feasible", "travel time", "comm failure", "collisions")]
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]


def handover_finding(results: dict) -> str:
    """The previous team's finding, checked against this page's runs."""
    s1 = "paper-4-robots"
    without = results[(s1, "adaptive", "without handover")]
    fixed = results[(s1, "fixed-topology", "tuned")]
    claim = ("The previous team found that without handover `adaptive` on scenario 1 is as "
             "infeasible as `fixed-topology`: robot 4 never arrives.")
    if "error" in without or "error" in fixed:
        return claim + " These runs could not check it: one of them raised an error."
    ref = (f"`fixed-topology` with the tuned planner is "
           f"{'feasible' if fixed['feasible'] else 'infeasible'}"
           + (f" ({_ids(fixed['not_arrived'])} not arrived)" if fixed["not_arrived"] else ""))
    if not without["feasible"] and 4 in without["not_arrived"]:
        verdict = "These runs confirm it"
    elif not without["feasible"]:
        verdict = "These runs confirm it in part (infeasible, but robot 4 does arrive)"
    else:
        verdict = "These runs do not confirm it"
    return (f"{claim} {verdict}: the tuned planner without handover is "
            f"{'feasible' if without['feasible'] else 'infeasible'}"
            + (f" ({_ids(without['not_arrived'])} not arrived)" if without["not_arrived"] else "")
            + f", and {ref}.")


def unchanged(results: dict) -> str:
    """The additions whose removal leaves both runs exactly as tuned."""
    same = [key for key in TUNED
            if all("error" not in results[(n, "adaptive", f"without {key}")]
                   and results[(n, "adaptive", f"without {key}")]["fingerprint"]
                   == results[(n, "adaptive", "tuned")]["fingerprint"] for n in SCENARIOS)]
    if not same:
        return ""
    return (f"Without {', '.join(f'`{k}`' for k in same)} both runs are the tuned planner's "
            "exactly (the same message log, so the same motion): on these two scenarios, "
            "with no loss or crash, they never change a decision ([faults.md](faults.md) "
            "has runs with faults).")


def directions(results: dict) -> str:
    """The paper's directions (fixed-topology infeasible, collision-only
    disconnected about half the time), over the three planners."""
    runs = [(label, results[(n, a, label)]) for label in REFERENCES for n in SCENARIOS
            for a in OTHER_ALGORITHMS]
    if any("error" in r for _, r in runs):
        return "Some of these runs raised an error; see the table."
    a2 = [results[(n, "fixed-topology", label)] for label in REFERENCES for n in SCENARIOS]
    a1 = {(label, n): results[(n, "collision-only", label)]["comm"]
          for label in REFERENCES for n in SCENARIOS}
    (low_label, _), low = min(a1.items(), key=lambda kv: kv[1])
    return ("The paper finds fixed-topology infeasible and collision-only disconnected about "
            "half the time (its figures are in [results.md](results.md)). Here "
            f"fixed-topology is infeasible in {sum(not r['feasible'] for r in a2)} of {len(a2)} "
            f"runs, and collision-only is disconnected for {low:.1f}–{max(a1.values()):.1f} % "
            f"of the mission, least under `{low_label}`.")


def loss_labels() -> list[str]:
    return ["safe"] + [f"safe without {key}" for key in LOSS_RULES]


def loss_section(results: dict) -> list[str]:
    """The rules of Links under loss, off one at a time, under loss: per case
    the mean comm failure and travel time over LOSS_SEEDS, the runs with a
    collision and the runs in which some robot did not arrive."""
    lines = ["", "## The rules of Links under loss, under loss", "",
             *textwrap.wrap(
                 "These rules change nothing above, where no message is lost. Here each is "
                 f"switched off alone in `safe` under loss, {len(LOSS_SEEDS)} seeds per case "
                 f"({LOSS_SEEDS.start}-{LOSS_SEEDS.stop - 1}, the scenario's own seed "
                 "replaced), bursts being p_bad 0.05 and p_good 0.25. Each cell: mean comm "
                 "failure, mean travel time of the runs in which every robot arrived, runs "
                 "with a collision, runs in which some robot did not arrive.",
                 90, break_on_hyphens=False), ""]
    columns = ["planner"] + list(LOSS_CASES)
    lines += ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for label in loss_labels():
        row = [f"**{label}**" if label == "safe" else
               f"without `{label.split()[-1]}` (safe: "
               f"{str(PROFILE_DEFAULTS['safe'][label.split()[-1]]).lower()})"]
        for case in LOSS_CASES:
            recs = [results[(case, label, str(seed))] for seed in LOSS_SEEDS]
            if any("error" in r for r in recs):
                row.append("error")
                continue
            travel = [r["travel"] for r in recs if r["travel"] is not None]
            row.append(f"{sum(r['comm'] for r in recs) / len(recs):.1f} %, "
                       f"{_num(sum(travel) / len(travel) if travel else None, ' s')}, "
                       f"{sum(r['collisions'] > 0 for r in recs)} collided, "
                       f"{sum(bool(r['not_arrived']) for r in recs)} not arrived")
        lines.append("| " + " | ".join(row) + " |")
    return lines


def page(results: dict, labels: list[str]) -> str:
    intro = (
        "The tuned planner is `planner.profile: paper` (Algorithms 3–4 as written) with every "
        "addition below on, at the value its row names; it was the default before the `safe` "
        "profile ([safety.md](safety.md)), which is the default now. Each row switches one "
        "addition off in the tuned planner (a number to 0, a switch to false), except "
        f"`{COURTESY}`, which the tuned planner leaves off and its row switches on. The "
        "reference rows are the tuned planner, the plain `paper` profile (every addition off) "
        "and the `safe` profile. "
        + " ".join(f"S{i} is {text}, `scenarios/{name}.yaml`, seed as in the file."
                   for i, (name, text) in enumerate(SCENARIOS.items(), 1))
        + " Travel time in brackets: the difference from the tuned planner. Comm failure is "
          "the share of the mission a robot had no path to the leader ([outputs.md](outputs.md)).")
    lines = [
        f"<!-- Generated by `{COMMAND}`; do not edit by hand. -->",
        "",
        "# Additions to the paper's planner",
        "",
        f"Generated by `{COMMAND}` from fresh runs; do not edit by hand.",
        "",
        *textwrap.wrap(intro, 90, break_on_hyphens=False),
        "",
        "## One addition at a time, `adaptive`",
        "",
    ] + header(["planner", "what the addition is for"])
    tuned = {name: results[(name, "adaptive", "tuned")] for name in SCENARIOS}
    planner_values = planners()
    for label in [x for x in labels if not x.startswith("safe without ")]:
        if label.startswith(("without ", "with ")):
            key = label.split(" ", 1)[1]
            how, value = label.split(" ")[0], planner_values[label][1][key]
            shown = TUNED[key] if how == "without" else value
            row = [f"{how} `{key}` ({'tuned: ' if how == 'without' else ''}{str(shown).lower()})",
                   purpose(key)]
        else:
            row = [f"**{label}**", "reference"]
        for name in SCENARIOS:
            row += cells(results[(name, "adaptive", label)], tuned[name])
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "## The `safe` profile's own rules, one at a time, `adaptive`", "",
              *textwrap.wrap(
                  "Each row switches one of the rules of [safety.md](safety.md) (the "
                  "tie-breaking rules of Liveness, and `relax_fade` and `last_access_unlinked` of "
                  "Links under loss) off in "
                  "the `safe` profile (`relax_fade` to 1). Travel time in brackets: the "
                  "difference from `safe`.", 90, break_on_hyphens=False), ""]
    lines += header(["planner", "what the rule is for"])
    safe = {name: results[(name, "adaptive", "safe")] for name in SCENARIOS}
    for key in SAFE_RULES:
        row = [f"without `{key}` (safe: {str(PROFILE_DEFAULTS['safe'][key]).lower()})",
               purpose(key)]
        for name in SCENARIOS:
            row += cells(results[(name, "adaptive", f"safe without {key}")], safe[name])
        lines.append("| " + " | ".join(row) + " |")
    lines += loss_section(results)
    same = unchanged(results)
    lines += ["", *textwrap.wrap(handover_finding(results), 90, break_on_hyphens=False), "",
              *([*textwrap.wrap(same, 90, break_on_hyphens=False), ""] if same else []),
              "## The paper's other planners", "",
              *textwrap.wrap(
                  "The same runs under the paper's other two algorithms (and `adaptive` again, "
                  "from the table above), for the plain `paper` profile, the tuned planner and "
                  "`safe`. Travel time in brackets: the difference from `adaptive` with the same "
                  "planner.", 90, break_on_hyphens=False), ""]
    lines += header(["algorithm", "planner"])
    for algorithm in OTHER_ALGORITHMS + ("adaptive",):
        for label in REFERENCES:
            row = [algorithm, label]
            for name in SCENARIOS:
                row += cells(results[(name, algorithm, label)], results[(name, "adaptive", label)])
            lines.append("| " + " | ".join(row) + " |")
    lines += ["", *textwrap.wrap(directions(results), 90, break_on_hyphens=False), ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "additions.md")
    args = parser.parse_args()
    start = time.perf_counter()
    planner_values = planners()
    jobs = {}
    for name in reversed(SCENARIOS):  # the longer runs first, so both workers end together
        for label, (profile, values) in planner_values.items():
            jobs[(name, "adaptive", label)] = (name, "adaptive", profile, values)
        for algorithm in OTHER_ALGORITHMS:
            for label in REFERENCES:
                profile, values = planner_values[label]
                jobs[(name, algorithm, label)] = (name, algorithm, profile, values)
    for case, (name, radio) in LOSS_CASES.items():
        for label in loss_labels():
            profile, values = planner_values[label]
            for seed in LOSS_SEEDS:
                jobs[(case, label, str(seed))] = (name, "adaptive", profile, values, seed, radio)
    print(f"{len(jobs)} runs on {WORKERS} processes", flush=True)
    results = run_all(jobs)
    args.out.write_text(page(results, list(planner_values)))
    print(f"{args.out}: written; wall time {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
