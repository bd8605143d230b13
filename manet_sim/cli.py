"""The command line: the only place for paths, printing and exit codes.

Exit status: 0 when the simulation ran (an infeasible mission is a result),
2 for bad input or usage (one clear message per problem, no traceback),
1 for an internal error.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import traceback
from pathlib import Path

from . import __version__
from .scenario import ALGORITHMS, Scenario, ScenarioError, load_scenario

EXIT_OK, EXIT_INTERNAL, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad usage: reported as one line, exit status 2."""


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0 or value >= 2**63:
        raise argparse.ArgumentTypeError(f"expected a whole number in [0, 2**63), got {text}")
    return value


def _algorithms(text: str) -> tuple[str, ...]:
    names = tuple(a.strip() for a in text.split(",") if a.strip())
    bad = [a for a in names if a not in ALGORITHMS]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated list of {', '.join(ALGORITHMS)}, got {text!r}")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"expected each algorithm once, got {text!r}")
    return names


def _common(parser: argparse.ArgumentParser, out: str, json_help: str) -> None:
    """--set, --seed, --out, --force and --json, shared by run and compare."""
    parser.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                        dest="overrides",
                        help="override a scenario key, dotted as in sweep files, the value read "
                             "as YAML (time.Ts=0.25, robots.0.goal='[8, 2]'); repeatable")
    parser.add_argument("--seed", type=_seed, help="override the scenario's seed")
    parser.add_argument("--out", metavar="DIR", type=Path, help=out)
    parser.add_argument("--force", action="store_true",
                        help="write into --out even if it already holds files")
    parser.add_argument("--json", action="store_true", help=json_help)


class _Parser(argparse.ArgumentParser):
    """Bad usage is one line (not the whole usage block), exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="manet-sim",
        description="Simulate robot teams planning their motion over a mobile ad hoc network.")
    parser.add_argument("--version", action="version", version=f"manet-sim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)

    run = sub.add_parser("run", help="run one scenario and write its trace")
    run.add_argument("file", metavar="FILE", help="scenario YAML file")
    run.add_argument("--algorithm", choices=ALGORITHMS, help="override the scenario's algorithm")
    _common(run, out="output folder (default: a new folder under runs/)",
            json_help="print the summary object alone, as JSON")
    run.add_argument("--no-plots", action="store_true",
                     help="skip the figures (trajectories, layers, distances, connectivity)")
    run.add_argument("--animate", action="store_true",
                     help="also write mission.gif: robots, safety discs, links, access tree")
    run.add_argument("--view", action="store_true",
                     help="also write view.html, the interactive replay (manet-sim view)")

    cmp = sub.add_parser("compare", help="run several algorithms on one scenario, side by side")
    cmp.add_argument("file", metavar="FILE", help="scenario YAML file")
    cmp.add_argument("--algorithms", nargs="+", metavar="NAME",
                     default=["collision-only,fixed-topology,adaptive"],
                     help="algorithms to run, separated by spaces or commas "
                          "(default: collision-only fixed-topology adaptive)")
    _common(cmp, out="also write each run's files into DIR/ALGORITHM/",
            json_help="print {scenario, seed, runs: [summary, ...]} as JSON")
    cmp.add_argument("--no-plots", action="store_true", help="with --out: skip the figures")

    live = sub.add_parser("live", help="run one scenario live: robots on asyncio over UDP on "
                                       "loopback, in scaled wall-clock time")
    live.add_argument("file", metavar="FILE", help="scenario YAML file")
    live.add_argument("--speed", type=_speed, default=1.0,
                      help="simulated seconds per wall-clock second (default: 1)")
    live.add_argument("--algorithm", choices=ALGORITHMS, help="override the scenario's algorithm")
    _common(live, out="output folder (default: a new folder under runs/)",
            json_help="print the summary object alone, as JSON")
    live.add_argument("--no-plots", action="store_true", help="skip the figures")

    val = sub.add_parser("validate", help="load and check a scenario, run nothing")
    val.add_argument("file", metavar="FILE", help="scenario YAML file")

    sub.add_parser("schema", help="print the scenario format as a JSON Schema (draft 2020-12)")

    swp = sub.add_parser("sweep", help="run a parameter sweep (SPEC §7); a rerun resumes it")
    swp.add_argument("file", metavar="FILE", help="sweep YAML file")
    swp.add_argument("--out", metavar="DIR", type=Path,
                     help="results folder (default: runs/sweep-NAME); an existing one is resumed")
    swp.add_argument("--workers", type=_workers, default=os.cpu_count() or 1,
                     help="processes (or LocalCluster workers) to run on "
                          f"(default: the number of cores, {os.cpu_count() or 1})")
    swp.add_argument("--scheduler", metavar="ADDRESS",
                     help="run on the Dask cluster at tcp://HOST:PORT, or 'local' to start a "
                          "Dask LocalCluster (needs the dask extra)")
    swp.add_argument("--plot", action="store_true",
                     help="also draw each metric against each swept parameter into DIR/plots/")
    swp.add_argument("--dry-run", action="store_true",
                     help="check the sweep and list its runs, run nothing")
    swp.add_argument("--keep-traces", choices=("failed", "all"),
                     help="also keep the run folders of the runs that collided or were "
                          "infeasible (failed), or of all, in DIR/traces/RUN_ID/ "
                          "(manet-sim view opens them)")

    view = sub.add_parser("view", help="write RUN_DIR/view.html: a self-contained, interactive "
                                       "replay of a run")
    view.add_argument("dir", metavar="RUN_DIR", type=Path, help="a run's output folder")

    exp = sub.add_parser("export", help="write a run as MCAP with Foxglove's schemas")
    exp.add_argument("dir", metavar="RUN_DIR", type=Path, help="a run's output folder")
    exp.add_argument("--mcap", metavar="FILE", type=Path, required=True,
                     help="the MCAP file to write (replaced if it exists)")

    plt = sub.add_parser("plot", help="draw the figures of a run's folder or a sweep's results")
    plt.add_argument("dir", metavar="DIR", type=Path,
                     help="a run's output folder, or a sweep's results folder")
    plt.add_argument("--animate", action="store_true",
                     help="for a run: also write mission.gif")
    return parser


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value <= 1000:
        raise argparse.ArgumentTypeError(f"expected a number above 0 and at most 1000, got {text!r}")
    return value


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if not 1 <= value <= 1024:
        raise argparse.ArgumentTypeError(f"expected a whole number from 1 to 1024, got {value}")
    return value


def _default_out(name: str, algorithm: str, seed: int) -> Path:
    base = Path("runs") / f"{name}-{algorithm}-seed{seed}"
    candidate, k = base, 2
    while candidate.exists() and (not candidate.is_dir() or any(candidate.iterdir())):
        candidate = base.with_name(f"{base.name}-{k}")
        k += 1
    return candidate


def _prepare_out(out: Path, force: bool) -> None:
    """Make sure ``out`` can take a run's files without losing anything."""
    from .report import make_folder
    if out.is_dir() and any(out.iterdir()) and not force:
        raise UsageError(f"{out}: --out: folder already holds files; "
                         "choose another --out or pass --force to overwrite")
    problem = make_folder(out)
    if problem:
        raise UsageError(problem)


def _load(path: str, texts: list[str], *, refused: dict[str, str]) -> Scenario:
    """The scenario file with its --set overrides applied; ``refused`` maps
    keys that have an option of their own to that option."""
    if not texts:
        return load_scenario(path)
    from .scenario.overrides import parse_overrides, with_overrides
    from .scenario.yaml_source import read_document
    overrides = parse_overrides(texts)
    for o in overrides:
        if o.key in refused:
            raise UsageError(f"{o.source}: {o.key}: not settable with --set; "
                             f"use {refused[o.key]} instead")
    return with_overrides(read_document(str(path)), overrides)


def _figures(result, out: Path) -> None:
    from .plots import write_figures
    write_figures(result.trace, out, f"{result.scenario.name} · {result.scenario.algorithm}")


def _scenario_of(args) -> Scenario:
    """The scenario of run and live: the file, --set, then --algorithm and --seed."""
    scenario = _load(args.file, args.overrides, refused={"seed": "--seed"})
    changes = {}
    if args.algorithm:
        changes["algorithm"] = args.algorithm
    if args.seed is not None:
        changes["seed"] = args.seed
    return dataclasses.replace(scenario, **changes)


def _run(args) -> int:
    from .pipeline import simulate
    from .report import write_run
    from .world import AlgorithmUnavailable

    scenario = _scenario_of(args)
    out = args.out or _default_out(scenario.name, scenario.algorithm, scenario.seed)
    _prepare_out(out, args.force)
    try:
        result = simulate(scenario)
    except AlgorithmUnavailable as exc:
        raise UsageError(f"{args.file}: algorithm: {exc}; try --algorithm direct") from None
    write_run(result, out)
    if not args.no_plots:
        _figures(result, out)
    if args.animate:
        from .plots import animate
        animate(result.trace, out / "mission.gif",
                f"{result.scenario.name} · {result.scenario.algorithm}")
    if args.view:
        from .view import write_view
        write_view(out)
    _print_summary(result, out, args.json)
    return EXIT_OK


def _print_summary(result, out: Path, as_json: bool) -> None:
    from .report import human_summary
    if as_json:
        print(json.dumps(result.summary, allow_nan=False))
    else:
        print(human_summary(result.summary))
        print(f"  written to          {out}")


def _view(args) -> int:
    from .run_folder import RunFolderError
    from .view import ViewError, write_view
    try:
        path = write_view(args.dir)
    except (RunFolderError, ViewError) as exc:
        raise UsageError(str(exc)) from None
    print(f"  view {path}")
    return EXIT_OK


def _export(args) -> int:
    from .export import ExportError, export_mcap
    from .run_folder import RunFolderError
    try:
        count = export_mcap(args.dir, args.mcap)
    except (RunFolderError, ExportError) as exc:
        raise UsageError(str(exc)) from None
    print(f"  mcap {args.mcap} ({count} messages)")
    return EXIT_OK


def _live(args) -> int:
    """Like run, on the live shell (manet_sim.live); Ctrl-C stops the run,
    whose outputs are still written, with exit status 130."""
    from .live import run_live
    from .report import write_run
    from .world import AlgorithmUnavailable

    scenario = _scenario_of(args)
    out = args.out or _default_out(scenario.name + "-live", scenario.algorithm, scenario.seed)
    _prepare_out(out, args.force)
    try:
        run = run_live(scenario, args.speed)
    except AlgorithmUnavailable as exc:
        raise UsageError(f"{args.file}: algorithm: {exc}; try --algorithm direct") from None
    result = run.result
    write_run(result, out)
    if not args.no_plots:
        _figures(result, out)
    _print_summary(result, out, args.json)
    if run.interrupted:
        print("manet-sim: interrupted; the run so far is written", file=sys.stderr)
        return 130
    return EXIT_OK


def _compare(args) -> int:
    from .pipeline import simulate
    from .report import comparison_table, write_run

    try:
        algorithms = _algorithms(",".join(args.algorithms))
    except argparse.ArgumentTypeError as exc:
        raise UsageError(f"manet-sim compare: --algorithms: {exc}") from None
    scenario = _load(args.file, args.overrides,
                     refused={"seed": "--seed", "algorithm": "--algorithms"})
    if args.seed is not None:
        scenario = dataclasses.replace(scenario, seed=args.seed)
    if args.out:
        _prepare_out(args.out, args.force)
    runs = []
    for algorithm in algorithms:
        result = simulate(dataclasses.replace(scenario, algorithm=algorithm))
        if args.out:
            write_run(result, args.out / algorithm)
            if not args.no_plots:
                _figures(result, args.out / algorithm)
        runs.append(result.summary)
    if args.json:
        from .provenance import collect
        print(json.dumps({"scenario": scenario.name, "seed": scenario.seed, "runs": runs,
                          "provenance": collect()}, allow_nan=False))
    else:
        print(comparison_table(runs))
        if args.out:
            print(f"written to {args.out}")
    return EXIT_OK


def _validate(args) -> int:
    scenario = load_scenario(args.file)
    print(f"{args.file}: ok ({len(scenario.robots)} robots, algorithm {scenario.algorithm}, "
          f"leader {scenario.leader!r})")
    return EXIT_OK


def _schema(args) -> int:
    from .scenario.schema import json_schema
    print(json.dumps(json_schema(), indent=2))
    return EXIT_OK


def _sweep(args) -> int:
    from . import sweep as sw
    from .report import atomic_write
    from .scenario.sweep_file import load_sweep

    spec = load_sweep(args.file)
    out = args.out or Path("runs") / f"sweep-{spec.name}"
    if args.dry_run:
        for run in spec.runs:
            print(run.run_id, run.replicate, run.seed, json.dumps(run.params))
        print(f"{args.file}: ok ({len(spec.runs)} runs)")
        return EXIT_OK
    results = sw.Results(out, spec)
    try:
        results.open()
    except sw.SweepSetupError as exc:
        raise UsageError(str(exc)) from None
    todo = [r for r in spec.runs if r.run_id not in results.records]
    try:
        pool = (sw.dask_pool(args.scheduler, args.workers) if args.scheduler
                else sw.local_pool(args.workers))
    except sw.SweepSetupError as exc:
        raise UsageError(str(exc)) from None
    print(f"sweep {spec.name}: {len(spec.runs)} runs, {len(spec.runs) - len(todo)} already in "
          f"{out}; running {len(todo)} on {pool.kind}", file=sys.stderr)
    bar = _progress(len(todo))
    try:
        sw.execute(todo, pool, results, progress=lambda run, outcome: bar.update(1),
                   in_flight=2 * args.workers, keep=args.keep_traces)
    except KeyboardInterrupt:
        bar.close()
        print(f"manet-sim: interrupted; {len(results.records)} of {len(spec.runs)} runs kept in "
              f"{out}; run the same command again to continue", file=sys.stderr)
        return 130
    except sw.ExecutorBroke as exc:
        bar.close()
        print(f"manet-sim: the executor failed ({exc}); {len(results.records)} of "
              f"{len(spec.runs)} runs kept in {out}; run the same command again to continue",
              file=sys.stderr)
        return EXIT_INTERNAL
    bar.close()
    records = sw.in_sweep_order(results.records.values(), spec)
    keys = list(spec.keys)
    rows = sw.aggregate(records, keys)
    atomic_write(out / sw.SUMMARY_CSV, sw.summary_csv(rows, keys))
    print(sw.summary_table(rows, keys))
    if args.plot:
        _sweep_plots(out, records, keys)
    errors = sum(r.get("status") != "ok" for r in records)
    print(f"written to {out}")
    if errors:
        print(f"manet-sim: {errors} run(s) raised; their error is in {out / sw.RESULTS_CSV}",
              file=sys.stderr)
        return EXIT_INTERNAL
    return EXIT_OK


def _progress(total: int):
    from tqdm import tqdm
    return tqdm(total=total, unit="run", file=sys.stderr, dynamic_ncols=True,
                disable=None if total else True)


def _sweep_plots(out: Path, records: list[dict], keys: list[str]) -> None:
    from .plots import sweep_figures
    written = sweep_figures(records, keys, out / "plots")
    for path in written:
        print(f"  figure {path}")
    if not written:
        print("  no figures: no parameter with two or more values besides the algorithm")


def _plot(args) -> int:
    """A sweep's figures when DIR holds results.jsonl, else a run's when it
    holds trajectories.csv."""
    from . import sweep as sw
    from .run_folder import TRAJECTORIES_FILE
    if not (args.dir / sw.RESULTS_JSONL).is_file():
        if (args.dir / TRAJECTORIES_FILE).is_file():
            return _plot_run(args)
        raise UsageError(f"{args.dir}: not a run's folder (no {TRAJECTORIES_FILE}) and "
                         f"not a sweep's results folder (no {sw.RESULTS_JSONL})")
    if args.animate:
        raise UsageError(f"{args.dir}: --animate: draws one run's mission; this is a sweep's "
                         "results folder")
    manifest = args.dir / sw.MANIFEST
    records = sw.read_records(args.dir)
    try:
        keys = json.loads(manifest.read_text())["keys"]
    except (OSError, ValueError, KeyError, TypeError):
        keys = list(dict.fromkeys(k for r in records for k in r.get("params", {})))
    _sweep_plots(args.dir, records, keys)
    return EXIT_OK


def _plot_run(args) -> int:
    from .plots import animate, write_figures
    from .run_folder import RunFolderError, read_run
    try:
        scenario, trace = read_run(args.dir)
    except RunFolderError as exc:
        raise UsageError(str(exc)) from None
    title = f"{scenario.name} · {scenario.algorithm}"
    written = write_figures(trace, args.dir, title)
    if args.animate:
        written.append(animate(trace, args.dir / "mission.gif", title))
    for path in written:
        print(f"  figure {path}")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return {"run": _run, "compare": _compare, "validate": _validate, "sweep": _sweep,
                "plot": _plot, "schema": _schema, "live": _live, "view": _view,
                "export": _export}[args.command](args)
    except ScenarioError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        return EXIT_USAGE
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("manet-sim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last line of defence
        if os.environ.get("MANET_SIM_DEBUG"):
            traceback.print_exc()
        print(f"manet-sim: internal error: {type(exc).__name__}: {exc} "
              "(set MANET_SIM_DEBUG=1 to see the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
