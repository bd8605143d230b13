"""Write docs/results.md from fresh runs: our Tables 1–2 next to the paper's.

    python docs/make_results.py                 # every paper scenario shipped
    python docs/make_results.py --out /tmp/r --scenarios paper-4-robots --algorithms direct,adaptive
    python docs/make_results.py --spread none    # skip the 16-robot spacing study

Each scenario runs under each algorithm; the page gets one table per
scenario (feasibility, travel time, communication failure as in the paper,
then our own columns), the paper's figures for that row, and a sentence for
every difference from the paper. Figures go to OUT/figures/SCENARIO/ALGORITHM/.

When it writes the repository's own page (the default --out, docs/) and
scenario 1 is in the set, it also replaces the table between the README's
results-table markers with the scenario-1 rows it computed, so the README
and docs/results.md always show the same runs.

With the 16-robot scenario in the set, the page also shows how its two
headline numbers (adaptive / collision-only travel time, collision-only
comm failure) move when the column's spacing changes (``--spread``: the
spacings, m; the shipped file uses 1.7) and when the leader sits mid-column
instead of at an end. Those runs use two processes.
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import manet_sim
from manet_sim.plots import plot_layers, plot_trajectories

ROOT = Path(__file__).resolve().parents[1]
README_SCENARIO = "paper-4-robots"  # the one scenario the README's table shows
START, END = "<!-- results-table:start -->", "<!-- results-table:end -->"
ALGORITHMS = ("direct", "collision-only", "fixed-topology", "adaptive")
PAPER_NAME = {"collision-only": "A1", "fixed-topology": "A2", "adaptive": "A3"}

# The paper's Tables 1-2: feasible, travel time (s), communication failure (%)
PAPER = {
    "paper-4-robots": {"collision-only": (True, 9.13, 49.0), "fixed-topology": (False, None, None),
                       "adaptive": (True, 9.54, 0.0)},
    "paper-16-robots": {"collision-only": (True, 11.5, 61.0), "fixed-topology": (False, None, None),
                        "adaptive": (True, 12.43, 0.0)},
}


# Why a scenario's numbers can differ from the paper's before any modelling
# choice comes in.
CAVEATS = {
    "paper-16-robots": "The paper only draws this layout (Fig. 12); ours is designed in its "
                       "spirit (see the scenario file), so travel times and failure shares "
                       "compare in kind, not in value.",
}


def _num(x, unit="", digits=2) -> str:
    return "—" if x is None else f"{x:.{digits}f}{unit}"


def differences(name: str, s: dict) -> list[str]:
    """One sentence per way a run differs from the paper's row."""
    paper = PAPER.get(name, {}).get(s["algorithm"])
    if paper is None:
        return []
    feasible, travel, comm = paper
    out = []
    if s["feasible"] != feasible:
        out.append(f"{s['algorithm']}: the paper finds it {'feasible' if feasible else 'infeasible'},"
                   f" we do not ({s['collisions']} collisions, "
                   f"{sum(r['arrival_s'] is None for r in s['robots'])} robots not arrived).")
    why = "The layout is ours (see above)." if name in CAVEATS else None
    if travel is not None and s["travel_time_s"] is not None:
        gap = s["travel_time_s"] - travel
        if abs(gap) > 0.05:
            out.append(f"{s['algorithm']}: travel time {gap:+.2f} s against the paper. " + (
                why or f"Ours counts a robot as arrived within "
                       f"{manet_sim.load_scenario(_path(name)).goal_tolerance} m of its goal; the "
                       f"paper does not say how it measured."))
    if comm is not None and s["comm_failure_pct"] is not None and abs(s["comm_failure_pct"] - comm) > 1:
        out.append(f"{s['algorithm']}: communication failure {s['comm_failure_pct']:.1f} % against "
                   f"the paper's {comm:.0f} %. " + (
                       why or f"Measured on our sample grid of "
                              f"{manet_sim.load_scenario(_path(name)).time.sample_step} s."))
    return out


def _path(name: str) -> Path:
    return ROOT / "scenarios" / f"{name}.yaml"


def run_scenario(name: str, algorithms, out: Path) -> tuple[list[dict], list[str]]:
    base = manet_sim.load_scenario(_path(name))
    summaries, figures = [], []
    for algorithm in algorithms:
        result = manet_sim.simulate(dataclasses.replace(base, algorithm=algorithm))
        summaries.append(result.summary)
        folder = out / "figures" / name / algorithm
        folder.mkdir(parents=True, exist_ok=True)
        title = f"{name} · {algorithm}"
        for draw, file in ((plot_trajectories, "trajectories.png"), (plot_layers, "layers.png")):
            draw(result.trace, folder / file, title)
            figures.append((algorithm, (folder / file).relative_to(out).as_posix()))
    return summaries, figures


SHIPPED_SPACING = 1.7  # m, between neighbours in scenarios/paper-16-robots.yaml
SPREAD = (1.55, 1.6, 1.65, 1.7, 1.75)
MIDDLE_LEADER = 8  # the alternative leader in the spread study: mid-column


def spaced_run(job: tuple[float, object, str]) -> dict:
    """The 16-robot scenario with its y coordinates scaled to another spacing
    and, optionally, another leader."""
    spacing, leader, algorithm = job
    base = manet_sim.load_scenario(_path("paper-16-robots"))
    k = spacing / SHIPPED_SPACING
    robots = tuple(dataclasses.replace(r, start=(r.start[0], r.start[1] * k),
                                       goal=(r.goal[0], r.goal[1] * k)) for r in base.robots)
    s = manet_sim.simulate(dataclasses.replace(base, robots=robots, leader=leader,
                                               algorithm=algorithm)).summary
    return {"spacing": spacing, "leader": leader, "algorithm": algorithm,
            "travel": s["travel_time_s"], "comm": s["comm_failure_pct"],
            "feasible": s["feasible"], "min_distance": s["min_distance_m"]}


def spread(spacings) -> list[str]:
    shipped = manet_sim.load_scenario(_path("paper-16-robots")).leader
    leaders = (shipped, MIDDLE_LEADER)
    jobs = [(x, lead, a) for lead in leaders for x in spacings
            for a in ("collision-only", "adaptive")]
    with ProcessPoolExecutor(2) as pool:
        runs = {(r["spacing"], r["leader"], r["algorithm"]): r for r in pool.map(spaced_run, jobs)}
    lines = ["## How much the 16-robot numbers depend on the layout", "",
             "The same scenario with the column's spacing scaled (start and goal y "
             f"coordinates alike), with the shipped leader (robot {shipped}, an end of the "
             f"column) and with robot {MIDDLE_LEADER} (mid-column) as leader; everything "
             "else as shipped.", "",
             "| spacing | leader | collision-only | comm failure | adaptive | comm failure | ratio |",
             "|---|---|---|---|---|---|---|"]

    def cell(r):
        return _num(r["travel"], " s") + ("" if r["feasible"] else
                                          f" (infeasible, {r['min_distance']:.2f} m apart)")
    summary = []
    for lead in leaders:
        ratios, infeasible = [], 0
        for x in spacings:
            a1, a3 = runs[(x, lead, "collision-only")], runs[(x, lead, "adaptive")]
            ratio = a3["travel"] / a1["travel"] if a1["travel"] and a3["travel"] else None
            ratios += [] if ratio is None else [ratio]
            infeasible += not a3["feasible"]
            shipped_row = x == SHIPPED_SPACING and lead == shipped
            lines.append(f"| {x:g} m{' (shipped)' if shipped_row else ''} | {lead} | {cell(a1)} | "
                         f"{_num(a1['comm'], ' %', 1)} | {cell(a3)} | "
                         f"{_num(a3['comm'], ' %', 1)} | {_num(ratio, '', 3)} |")
        if ratios:
            summary.append(f"with robot {lead} as leader the ratio lies between "
                           f"{min(ratios):.2f} and {max(ratios):.2f}"
                           + (f" and adaptive is infeasible at {infeasible} of {len(spacings)} "
                              f"spacings" if infeasible else ""))
    if summary:
        lines += ["", "Adaptive over collision-only travel time (paper: 1.08): "
                  + "; ".join(summary) + ". Small changes of the layout change which robots "
                  "must wait for their relays, so one layout's ratio is a sample, not a "
                  "constant."]
    return lines + [""]


def page(results: dict, extra: list[str] = ()) -> str:
    lines = [
        "# Results: the paper's comparison, rerun",
        "",
        "Written by `python docs/make_results.py` from fresh runs; do not edit by hand.",
        "Travel time counts a robot as arrived within `goal_tolerance` of its goal;",
        "communication failure is the share of the mission a non-leader robot had no",
        "path to the leader in the true unit-disk graph ([outputs.md](outputs.md)).",
        "",
    ]
    for name, (summaries, figures) in results.items():
        lines += [f"## {name}", ""]
        if name in CAVEATS:
            lines += [CAVEATS[name], ""]
        lines += [
                  "| algorithm | feasible | travel time | comm failure | paper (feasible, travel, comm) "
                  "| routing failure | min distance | messages | median solve |",
                  "|---|---|---|---|---|---|---|---|---|"]
        notes = []
        for s in summaries:
            paper = PAPER.get(name, {}).get(s["algorithm"])
            paper_cell = "—" if paper is None else (
                f"{PAPER_NAME[s['algorithm']]}: {'yes' if paper[0] else 'no'}, "
                f"{_num(paper[1], ' s')}, {_num(paper[2], ' %', 0)}")
            lines.append(
                f"| {s['algorithm']} | {'yes' if s['feasible'] else 'no'} | "
                f"{_num(s['travel_time_s'], ' s')} | {_num(s['comm_failure_pct'], ' %', 1)} | "
                f"{paper_cell} | {_num(s['routing_failure_pct'], ' %', 1)} | "
                f"{_num(s['min_distance_m'], ' m', 3)} | {s['messages_sent']} | "
                f"{_num(s['solver']['median_ms'], ' ms')} |")
            notes += differences(name, s)
        lines.append("")
        if notes:
            lines += ["Differences from the paper:", ""] + [f"- {n}" for n in notes] + [""]
        for algorithm, fig in figures:
            lines.append(f"![{name} {algorithm}]({fig})")
        lines.append("")
    lines += list(extra)
    missing = [name for name in PAPER if name not in results]
    if missing:
        lines += ["## Not run", ""] + [f"- {name}: {'no scenario file yet' if not _path(name).exists() else 'not asked for'}"
                                      for name in missing] + [""]
    return "\n".join(lines)


def _listed(ids) -> str:
    """'1', '1 and 2', '1, 2 and 3'."""
    ids = [str(i) for i in ids]
    return ids[0] if len(ids) == 1 else ", ".join(ids[:-1]) + " and " + ids[-1]


def why_infeasible(s: dict) -> str:
    """What made a run infeasible, in a few words."""
    reasons = []
    pairs = s["collision_pairs"]
    if len(pairs) == 1:
        reasons.append(f"robots {_listed(pairs[0])} collide")
    elif pairs:
        reasons.append(f"{len(pairs)} pairs collide")
    missing = [r["id"] for r in s["robots"] if r["arrival_s"] is None]
    if missing:
        reasons.append(f"robot {missing[0]} never reaches its goal" if len(missing) == 1
                       else f"robots {_listed(missing)} never reach their goals")
    if s.get("limits_exceeded"):
        reasons.append(f"robots {_listed(s['limits_exceeded'])} exceed their limits")
    return "; ".join(reasons)


def readme_table(name: str, summaries: list[dict]) -> str:
    """The README's block: one scenario's runs against the paper's row."""
    seeds = sorted({s["seed"] for s in summaries})
    lines = [f"`manet-sim run scenarios/{name}.yaml --algorithm NAME --json`, "
             f"seed {', '.join(map(str, seeds))}:", "",
             "| algorithm | feasible | travel time | comm failure | routing failure "
             "| min distance | paper |",
             "|---|---|---|---|---|---|---|"]
    for s in summaries:
        a = s["algorithm"]
        paper = PAPER.get(name, {}).get(a)
        paper_cell = ("—" if paper is None else "no" if not paper[0]
                      else f"yes, {_num(paper[1], ' s')}, {_num(paper[2], ' %', 0)}")
        feasible = "yes" if s["feasible"] else f"no ({why_infeasible(s)})"
        lines.append(
            f"| `{a}`{f' ({PAPER_NAME[a]})' if a in PAPER_NAME else ''} | {feasible} | "
            f"{_num(s['travel_time_s'], ' s')} | {_num(s['comm_failure_pct'], ' %', 1)} | "
            f"{_num(s['routing_failure_pct'], ' %', 1)} | "
            f"{_num(s['min_distance_m'], ' m', 3)} | {paper_cell} |")
    return "\n".join(lines)


def replace_block(path: Path, block: str) -> bool:
    """Put ``block`` between the results-table markers of ``path``; False
    when the file has no such markers."""
    text = path.read_text(encoding="utf-8")
    if START not in text or END not in text:
        return False
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    path.write_text(f"{head}{START}\n{block}\n{END}{tail}", encoding="utf-8")
    return True


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    parser.add_argument("--scenarios", default=",".join(n for n in PAPER if _path(n).exists()))
    parser.add_argument("--algorithms", default=",".join(ALGORITHMS))
    parser.add_argument("--spread", default=",".join(map(str, SPREAD)),
                        help="spacings (m) for the 16-robot layout study, or 'none'")
    args = parser.parse_args(argv)
    algorithms = [a for a in args.algorithms.split(",") if a]
    results = {name: run_scenario(name, algorithms, args.out)
               for name in args.scenarios.split(",") if name}
    extra = []
    if "paper-16-robots" in results and args.spread != "none":
        extra = spread([float(x) for x in args.spread.split(",") if x])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.md").write_text(page(results, extra), encoding="utf-8")
    print(f"wrote {args.out / 'results.md'}")
    if README_SCENARIO in results and args.out.resolve() == (ROOT / "docs").resolve():
        if replace_block(ROOT / "README.md", readme_table(README_SCENARIO,
                                                          results[README_SCENARIO][0])):
            print("README.md: results table updated")


if __name__ == "__main__":
    main()
