"""Run a sweep (SPEC §7): one task per run on any concurrent.futures.Executor,
every finished run appended to the results as one whole line.

The coordinating process alone writes ``DIR/results.jsonl`` and
``DIR/results.csv``. Each record is written with a single ``write`` on a
file opened for appending and then synced, so a killed sweep leaves whole
lines only; a rerun reads them, drops a torn last line should the machine
itself have failed mid-write, rebuilds the CSV from the JSON lines and runs
only what is missing. A run whose simulation raises is recorded with its
error (status ``error``) and counts as finished; an executor that breaks
(a worker killed, a cluster lost) stops the sweep without recording the
runs it was holding, so a rerun does them.

``results.jsonl`` records: ``run_id``, ``params``, ``replicate``, ``seed``
(the run's scenario seed), ``command`` (the ``manet-sim run BASE --set k=v
... --seed SEED`` line that repeats the run), ``status``, ``error``,
``wall_s`` and ``summary`` (the summary.json object, or null after an error).

``summary.csv`` has, per parameter combination and metric, ``_mean``,
``_std``, ``_ci95`` and ``_n`` over the seeds. For continuous metrics
``ci95`` is the half-width of the 95 % t-interval, mean ± ci95. The shares
(``feasible``, and ``collisions`` as the share of runs with one) get the 95 %
Wilson score interval instead, which stays inside [0, 1] and is sensible for
a handful of runs: its bounds are the extra columns ``feasible_low``,
``feasible_high``, ``collisions_low`` and ``collisions_high`` (appended after
the others), and their ``ci95`` is half its width, (high − low) / 2. That
interval is not centred on the mean, so draw or quote it by its bounds.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import shlex
import time
from dataclasses import dataclass
from pathlib import Path

from .scenario.sweep_file import RunSpec, Sweep

RESULTS_JSONL = "results.jsonl"
RESULTS_CSV = "results.csv"
SUMMARY_CSV = "summary.csv"
MANIFEST = "sweep.json"

# summary fields copied into results.csv, by dotted path into summary.json
SUMMARY_COLUMNS = (
    "scenario", "algorithm", "feasible", "travel_time_s", "travel_time_survivors_s",
    "robots_failed", "comm_failure_pct",
    "routing_failure_pct", "min_distance_m", "collisions", "max_speed", "max_accel",
    "messages_sent", "messages_delivered", "messages_lost", "solver.solves",
    "solver.median_ms", "solver.p90_ms", "solver.failures", "solver.relaxed",
    "solver.stale_rounds", "solver.max_violation", "layer_stretch.stretched_pct", "t_end",
    "fingerprint",
)
# metrics aggregated over seeds in summary.csv (feasible and collisions as rates)
METRICS = ("feasible", "travel_time_s", "travel_time_survivors_s", "comm_failure_pct", "routing_failure_pct",
           "min_distance_m", "collisions", "messages_sent", "solver.median_ms",
           "solver.stale_rounds")
SHARES = ("feasible", "collisions")  # 0 or 1 per run: a Wilson interval, not a t-interval
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
RUN_COLUMNS = ("run_id", "replicate", "seed", "status", "error", "wall_s")


class SweepSetupError(Exception):
    """The sweep cannot start: its folder or its executor (one line, exit 2)."""


# --- the task, run in a worker -------------------------------------------------


KEEP_TRACES = ("failed", "all")
TRACES_DIR = "traces"  # DIR/traces/RUN_ID/: kept run folders


def run_task(source: str, data: dict, keep: str | None = None,
             folder: str | None = None) -> dict:
    """Simulate one run; never raises for a failure of the run itself. With
    ``keep`` ("failed": runs that collided or were infeasible; "all") the
    worker writes the run's folder (as ``manet-sim run --no-plots``) into
    ``folder``; ``trace`` in the outcome then names it."""
    started = time.perf_counter()
    try:
        from .pipeline import simulate
        from .scenario.load import build_scenario
        from .scenario.yaml_source import Document
        result = simulate(build_scenario(Document(source, data)))
        summary = result.summary
        kept = None
        if keep == "all" or (keep == "failed" and (not summary["feasible"]
                                                   or summary["collisions"])):
            from .report import write_run
            write_run(result, Path(folder))
            kept = folder
        return {"status": "ok", "error": None, "summary": summary, "trace": kept,
                "wall_s": round(time.perf_counter() - started, 3)}
    except Exception as exc:  # noqa: BLE001 - recorded with the run, the sweep goes on
        return {"status": "error", "error": f"{type(exc).__name__}: {exc}", "summary": None,
                "wall_s": round(time.perf_counter() - started, 3)}


def _worker_init(coordinator: int) -> None:
    """Workers leave Ctrl-C to the coordinator, which stops them itself, and
    exit within a second should the coordinator be killed outright."""
    import signal
    import threading
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    parent = os.getppid()

    def gone() -> bool:
        if os.getppid() != parent:  # the process that started this one has exited
            return True
        if not os.path.isdir("/proc"):  # no procfs: a killed coordinator shows as gone later
            try:
                os.kill(coordinator, 0)
                return False
            except ProcessLookupError:
                return True
        try:
            with open(f"/proc/{coordinator}/stat", "rb") as fh:
                return fh.read().split(b")")[-1].split()[0] == b"Z"  # killed, not yet reaped
        except FileNotFoundError:
            return True
        except OSError:
            return False

    def watch():
        while not gone():
            time.sleep(0.5)
        os._exit(0)
    threading.Thread(target=watch, daemon=True).start()


# --- executors -----------------------------------------------------------------


@dataclass
class Pool:
    """An executor and how to close it; ``kind`` names it in messages."""

    executor: cf.Executor
    kind: str
    closers: tuple = ()

    def close(self, *, abort: bool = False) -> None:
        if abort:  # execute() has cancelled what had not started; stop what runs
            processes = getattr(self.executor, "_processes", None) or {}
            for p in list(processes.values()):
                p.terminate()
        try:
            self.executor.shutdown(wait=not abort, cancel_futures=True)
        except TypeError:  # Dask's ClientExecutor has no cancel_futures
            self.executor.shutdown(wait=not abort)
        for close in self.closers:
            close()


def local_pool(workers: int) -> Pool:
    import multiprocessing
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else None
    context = multiprocessing.get_context(method)
    if method == "forkserver":
        context.set_forkserver_preload(["manet_sim.pipeline", "manet_sim.sweep"])
    executor = cf.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                      initializer=_worker_init, initargs=(os.getpid(),))
    return Pool(executor, f"{workers} local process{'es' if workers != 1 else ''}")


def dask_pool(scheduler: str, workers: int) -> Pool:
    """``scheduler`` is a ``tcp://HOST:PORT`` address, or ``local`` for a new
    LocalCluster of ``workers`` single-threaded processes."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise SweepSetupError("--scheduler needs Dask: pip install 'manet-sim[dask]'") from None
    closers = []
    if scheduler == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
        closers = [client.close, cluster.close]
        kind = f"a Dask LocalCluster of {workers} worker{'s' if workers != 1 else ''}"
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise SweepSetupError(f"--scheduler: cannot reach {scheduler} ({exc})") from None
        closers = [client.close]
        kind = f"the Dask cluster at {scheduler}"
    return Pool(client.get_executor(pure=False), kind, tuple(closers))


# --- results on disk --------------------------------------------------------------


def _flat(summary: dict | None, column: str):
    node = summary
    for part in column.split("."):
        if not isinstance(node, dict):
            return None
        node = node.get(part)
    return node


def _csv_cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


class Results:
    """The results folder of one sweep: what is done, and appending more."""

    def __init__(self, out: Path, sweep: Sweep):
        self.out = out
        self.sweep = sweep
        self.keys = list(sweep.keys)
        self.records: dict[str, dict] = {}
        self.jsonl = out / RESULTS_JSONL
        self.csv = out / RESULTS_CSV

    @property
    def columns(self) -> list[str]:
        return list(RUN_COLUMNS) + [f"param.{k}" for k in self.keys] + list(SUMMARY_COLUMNS)

    def open(self) -> None:
        """Create the folder or take up the sweep found there."""
        from .report import atomic_write, make_folder
        problem = make_folder(self.out)
        if problem:
            raise SweepSetupError(problem)
        manifest = self.out / MANIFEST
        mine = {"sweep": self.sweep.name, "base": self.sweep.base,
                "sweep_seed": self.sweep.sweep_seed, "base_digest": self.sweep.base_digest}
        found = None
        if manifest.exists():
            try:
                found = json.loads(manifest.read_text())
            except (OSError, ValueError):
                found = None
            if not isinstance(found, dict) or found.get("base_digest") != mine["base_digest"] \
                    or found.get("sweep_seed") != mine["sweep_seed"]:
                raise SweepSetupError(
                    f"{self.out}: --out: holds results of another sweep (or of this one before "
                    "its base scenario or seed changed); choose another --out")
        elif any(p.name not in (RESULTS_JSONL, RESULTS_CSV) for p in self.out.iterdir()):
            raise SweepSetupError(f"{self.out}: --out: folder holds files that are not "
                                   "a sweep's; choose another --out")
        mine["keys"] = self.keys
        # provenance once per sweep: what started it, and what resumed it
        from .provenance import collect
        previous = found if isinstance(found, dict) else {}
        mine["provenance"] = previous.get("provenance") or collect()
        mine["resumed"] = list(previous.get("resumed", [])) + ([collect()] if previous else [])
        atomic_write(manifest, json.dumps(mine, indent=2) + "\n")
        self._read_done()
        atomic_write(self.csv, "".join(self._csv_line(r) for r in [None, *self.records.values()]))

    def _read_done(self) -> None:
        if not self.jsonl.exists():
            return
        raw = self.jsonl.read_bytes()
        whole = raw.rfind(b"\n") + 1
        if whole != len(raw):  # a torn last line: only a machine failure leaves one
            with open(self.jsonl, "r+b") as fh:
                fh.truncate(whole)
        for record in read_records(self.out):
            self.records[record["run_id"]] = record
            for k in record.get("params", {}):
                if k not in self.keys:
                    self.keys.append(k)

    def _csv_line(self, record: dict | None) -> str:
        if record is None:
            return ",".join(self.columns) + "\n"
        params = record.get("params", {})
        cells = [record.get(c) for c in RUN_COLUMNS]
        cells += [params.get(k) for k in self.keys]
        cells += [_flat(record.get("summary"), c) for c in SUMMARY_COLUMNS]
        return ",".join(_csv_cell(c) for c in cells) + "\n"

    def append(self, record: dict) -> None:
        for path, text in ((self.jsonl, json.dumps(record, allow_nan=False) + "\n"),
                           (self.csv, self._csv_line(record))):
            fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, text.encode("utf-8"))
                os.fsync(fd)
            finally:
                os.close(fd)
        self.records[record["run_id"]] = record


def repeat_command(run: RunSpec) -> str:
    """The shell command that repeats ``run`` on its own: ``manet-sim run
    BASE --set k=v ... --seed SEED``, BASE as the sweep names it."""
    from .scenario.overrides import override_text
    words = ["manet-sim", "run", run.source]
    for key, value in run.params.items():
        words += ["--set", override_text(key, value)]
    words += ["--seed", str(run.seed)]
    return shlex.join(words)


def record_of(run: RunSpec, outcome: dict) -> dict:
    record = {"run_id": run.run_id, "params": run.params, "replicate": run.replicate,
              "seed": run.seed, "command": repeat_command(run), "status": outcome["status"],
              "error": outcome["error"], "wall_s": outcome["wall_s"],
              "summary": outcome["summary"]}
    if outcome.get("trace"):
        record["trace"] = f"{TRACES_DIR}/{run.run_id}"
    return record


# --- running -------------------------------------------------------------------------


class ExecutorBroke(Exception):
    """The executor failed (not a run): the sweep stops, finished runs are kept."""


def execute(runs: list[RunSpec], pool: Pool, results: Results, *, progress=None,
            task=run_task, in_flight: int | None = None, keep: str | None = None) -> int:
    """Run ``runs`` on ``pool``, appending each record as it finishes; returns
    the number recorded. At most ``in_flight`` tasks are queued at a time (two
    per worker by default), so Ctrl-C and a lost cluster cost little. With
    ``keep``, the workers write the folders of the runs it names under
    ``results.out / TRACES_DIR`` (which they must be able to reach: local
    processes and a LocalCluster can)."""
    limit = in_flight or 2 * max(1, os.cpu_count() or 1)
    queue = iter(runs)
    running: dict[cf.Future, RunSpec] = {}
    done = 0

    def fill():
        while len(running) < limit:
            run = next(queue, None)
            if run is None:
                return
            extra = (keep, str(results.out / TRACES_DIR / run.run_id)) if keep else ()
            running[pool.executor.submit(task, *run.task(), *extra)] = run

    try:
        fill()
        while running:
            finished, _ = cf.wait(list(running), return_when=cf.FIRST_COMPLETED)
            for future in finished:
                run = running.pop(future)
                try:
                    outcome = future.result()
                except Exception as exc:  # noqa: BLE001 - the executor, not the run
                    raise ExecutorBroke(f"{type(exc).__name__}: {exc}") from None
                results.append(record_of(run, outcome))
                done += 1
                if progress is not None:
                    progress(run, outcome)
            fill()
    except BaseException:
        for future in running:
            future.cancel()
        pool.close(abort=True)
        raise
    pool.close()
    return done


# --- aggregation -----------------------------------------------------------------------


def _t95(n: int) -> float:
    from scipy.stats import t
    return float(t.ppf(0.975, n - 1))


def stats(values: list[float]) -> dict:
    """n, mean, sample standard deviation and the 95 % t-interval half-width."""
    n = len(values)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "ci95": None}
    mean = math.fsum(values) / n
    if n == 1:
        return {"n": 1, "mean": mean, "std": None, "ci95": None}
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    return {"n": n, "mean": mean, "std": std, "ci95": _t95(n) * std / math.sqrt(n)}


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a share: inside [0, 1] and not degenerate
    at 0 or n successes, unlike mean ± t-interval on a few 0/1 runs."""
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact where rounding is not
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


def share_stats(values: list[float]) -> dict:
    """stats() of 0/1 values, with the 95 % Wilson interval as ``low`` and
    ``high`` and half its width as ``ci95``."""
    st = stats(values)
    if st["n"] == 0:
        return {**st, "low": None, "high": None}
    low, high = wilson(round(math.fsum(values)), st["n"])
    return {**st, "ci95": (high - low) / 2, "low": low, "high": high}


def metric_stats(values: list[float], metric: str) -> dict:
    """share_stats() for the shares, stats() for the rest."""
    return share_stats(values) if metric in SHARES else stats(values)


def metric_values(records: list[dict], metric: str) -> list[float]:
    out = []
    for r in records:
        if r.get("status") != "ok":
            continue
        v = _flat(r.get("summary"), metric)
        if isinstance(v, bool):
            v = float(v)
        if metric == "collisions" and isinstance(v, (int, float)):
            v = float(v > 0)  # the share of runs with a collision
        if isinstance(v, (int, float)) and math.isfinite(v):
            out.append(float(v))
    return out


def aggregate(records: list[dict], keys: list[str]) -> list[dict]:
    """One row per parameter combination, in the order first met: the runs,
    the errors, and stats() of every metric over the seeds. Travel time is
    over the feasible runs only (it is undefined otherwise); see its n."""
    groups: dict[str, list[dict]] = {}
    for r in records:
        params = r.get("params", {})
        groups.setdefault(json.dumps([params.get(k) for k in keys]), []).append(r)
    rows = []
    for members in groups.values():
        params = members[0].get("params", {})
        row = {"params": {k: params.get(k) for k in keys}, "runs": len(members),
               "errors": sum(r.get("status") != "ok" for r in members)}
        for m in METRICS:
            row[m] = metric_stats(metric_values(members, m), m)
        rows.append(row)
    return rows


def summary_csv(rows: list[dict], keys: list[str]) -> str:
    """One line per parameter combination; the shares' Wilson bounds come
    last, after the columns every metric has."""
    bounds = [(m, s) for m in SHARES for s in ("low", "high")]
    head = keys + ["runs", "errors"] + [f"{m}_{s}" for m in METRICS for s in ("mean", "std",
                                                                            "ci95", "n")]
    head += [f"{m}_{s}" for m, s in bounds]
    lines = [",".join(head)]
    for row in rows:
        cells = [row["params"][k] for k in keys] + [row["runs"], row["errors"]]
        for m in METRICS:
            cells += [row[m][s] for s in ("mean", "std", "ci95", "n")]
        cells += [row[m].get(s) for m, s in bounds]
        lines.append(",".join(_csv_cell(c) for c in cells))
    return "\n".join(lines) + "\n"


def _pm(st: dict, scale: float = 1.0, digits: int = 2, unit: str = "") -> str:
    if st["mean"] is None:
        return "—"
    text = f"{st['mean'] * scale:.{digits}f}"
    if st["ci95"] is not None:
        text += f" ± {st['ci95'] * scale:.{digits}f}"
    return text + unit


def _share(st: dict) -> str:
    """A share in per cent with its Wilson interval: ``67 % [21, 94]``."""
    if st["mean"] is None:
        return "—"
    return f"{st['mean'] * 100:.0f} % [{st['low'] * 100:.0f}, {st['high'] * 100:.0f}]"


def summary_table(rows: list[dict], keys: list[str]) -> str:
    """The aggregated table as text: mean ± 95 % t-interval over seeds, and
    the shares with their 95 % Wilson interval in brackets. Keys that take
    one value only are left out (summary.csv has them)."""
    keys = [k for k in keys if len({json.dumps(r["params"][k], sort_keys=True)
                                    for r in rows}) > 1] or keys[:1]
    head = keys + ["runs", "feasible", "travel time (s)", "comm failure (%)", "min distance (m)",
                   "collided"]
    body = []
    for row in rows:
        body.append([_csv_cell(row["params"][k]) for k in keys] + [
            f"{row['runs']}" + (f" ({row['errors']} err)" if row["errors"] else ""),
            _share(row["feasible"]), _pm(row["travel_time_s"]),
            _pm(row["comm_failure_pct"], 1, 1), _pm(row["min_distance_m"], 1, 3),
            _share(row["collisions"])])
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body)]
    lines = ["  ".join(str(h).ljust(w) for h, w in zip(head, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(str(c).rjust(w) for c, w in zip(r, widths)) for r in body]
    return "\n".join(lines)


def read_records(out: Path) -> list[dict]:
    """The whole records of a results folder (a torn last line is skipped)."""
    records = []
    text = (out / RESULTS_JSONL).read_text(encoding="utf-8", errors="replace")
    for line in text.splitlines():
        try:
            record = json.loads(line)
        except ValueError:
            continue
        if isinstance(record, dict) and isinstance(record.get("run_id"), str):
            records.append(record)
    return records


def in_sweep_order(records, sweep: Sweep) -> list[dict]:
    """The records of ``sweep``'s runs, in the order the sweep file lists them
    (others, from an older version of the file, are left out)."""
    order = {r.run_id: i for i, r in enumerate(sweep.runs)}
    return sorted((r for r in records if r["run_id"] in order), key=lambda r: order[r["run_id"]])
