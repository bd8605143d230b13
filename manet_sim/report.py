"""Turn a Result into files and a human summary (SPEC §6).

Files are written to a temporary name in the target folder and moved into
place, so a crash never leaves a half-written trace behind. They get the
permissions the umask gives, like any file made with open(), so that a run
folder can be shared. CSV goes through the csv module: a robot id may hold a
comma, a quote or a line break.
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
import sys
from pathlib import Path

from .pipeline import Result
from .provenance import collect
from .scenario.dump import to_yaml
from .trace import NO_ACCESS, NO_LAYER, RoundLog, Trace

TRAJECTORY_COLUMNS = ("t", "robot", "x", "y", "vx", "vy", "ax", "ay", "layer", "access",
                      "update", "alive")
MESSAGE_COLUMNS = ("id", "t_send", "t_deliver", "kind", "src", "dst", "status",
                   "term", "update", "layer", "round")  # the last four: payload fields, if any
PLAN_COLUMNS = ("robot", "round", "segment", "t_start", "t_end",
                "c0x", "c0y", "c1x", "c1y", "c2x", "c2y", "c3x", "c3y")
TEMP_TRIES = 100  # random temporary names tried before giving up, as tempfile does


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder.

    The temporary file is created with mode 0o666 less the umask (what open()
    gives), not the 0o600 of tempfile.mkstemp, and os.replace keeps that mode.
    """
    fd, tmp = _create_temporary(path)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _create_temporary(path: Path) -> tuple[int, Path]:
    flags = (os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
             | getattr(os, "O_BINARY", 0))
    for _ in range(TEMP_TRIES):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary name for {path.name}")


def make_folder(out: Path) -> str | None:
    """Create ``out`` if needed; None when it can take files, else why not
    (one line, naming --out)."""
    if out.exists() and not out.is_dir():
        return f"{out}: --out: exists and is not a folder"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"{out}: --out: cannot create folder ({exc.strerror or exc})"
    if not os.access(out, os.W_OK | os.X_OK):
        return f"{out}: --out: folder is not writable"
    return None


def summary_json(summary: dict) -> str:
    return json.dumps(summary, indent=2, allow_nan=False) + "\n"


def _csv_writer(buf: io.StringIO, ids: list[str]):
    r"""A csv writer with "\n" line ends. Python before 3.12 leaves a field
    holding a bare "\r" unquoted when the line end is "\n"; ids with one
    get every field quoted instead, which every CSV reader takes."""
    quote_all = sys.version_info < (3, 12) and any("\r" in i for i in ids)
    return csv.writer(buf, lineterminator="\n",
                      quoting=csv.QUOTE_ALL if quote_all else csv.QUOTE_MINIMAL)


def trajectories_csv(trace: Trace) -> str:
    """One row per robot per sample. Built a column at a time (one list
    comprehension each) and written with one writerows call, so that little
    Python runs per row."""
    ids = [str(i) for i in trace.ids]
    n_samples, n = trace.layer.shape
    names = {NO_ACCESS: "", **dict(enumerate(ids))}
    pos, vel, acc = trace.pos, trace.vel, trace.acc
    columns = (
        [t for t in _fixed6(trace.t) for _ in range(n)],
        ids * n_samples,
        _fixed6(pos[..., 0]), _fixed6(pos[..., 1]),
        _fixed6(vel[..., 0]), _fixed6(vel[..., 1]),
        _fixed6(acc[..., 0]), _fixed6(acc[..., 1]),
        ["" if x == NO_LAYER else x for x in trace.layer.ravel().tolist()],
        [names[x] for x in trace.access.ravel().tolist()],
        ["" if x < 0 else x for x in trace.update.ravel().tolist()],
        trace.alive.ravel().astype(int).tolist(),
    )
    buf = io.StringIO()
    out = _csv_writer(buf, ids)
    out.writerow(TRAJECTORY_COLUMNS)
    out.writerows(zip(*columns))
    return buf.getvalue()


def _fixed6(values) -> list[str]:
    return [f"{x:.6f}" for x in values.ravel().tolist()]


def messages_csv(trace: Trace) -> str:
    ids = [str(i) for i in trace.ids]
    t_end = trace.t_end
    buf = io.StringIO()
    out = _csv_writer(buf, ids)
    out.writerow(MESSAGE_COLUMNS)
    out.writerows(_message_rows(trace, ids, t_end))
    return buf.getvalue()


def _payload_fields(message) -> tuple:
    """term, update, layer, round of a message ('' where it has none)."""
    def get(name):
        value = getattr(message, name, None)
        return "" if value is None else value
    return get("term"), get("update"), get("layer"), get("round")


def _message_rows(trace: Trace, ids: list[str], t_end: float):
    payloads = trace.messages.payloads
    fields: dict[int, tuple] = {}
    for m, t_send, t_deliver, kind, src, dst, lost in trace.messages.rows():
        extra = fields.get(m)
        if extra is None:
            fields.clear()
            extra = fields[m] = _payload_fields(payloads[m])
        if dst is None:
            yield (m, f"{t_send:.9f}", "", kind, ids[src], "", "unheard", *extra)
            continue
        status = "lost" if lost else ("delivered" if t_deliver <= t_end else "in_flight")
        when = "" if lost else f"{t_deliver:.9f}"
        yield (m, f"{t_send:.9f}", when, kind, ids[src], ids[dst], status, *extra)


def plans_csv(trace: Trace) -> str:
    """Every round's plan: one row per segment of the trajectory the robot
    followed from that round on, with its power coefficients in t - t_start
    (``core.trajectory``), exact to the last bit (repr of the floats)."""
    ids = [str(i) for i in trace.ids]
    buf = io.StringIO()
    out = _csv_writer(buf, ids)
    out.writerow(PLAN_COLUMNS)
    for robot, k, traj in trace.rounds.plans:
        for j, (c, t0, t1) in enumerate(zip(traj.coefs, traj.breaks[:-1], traj.breaks[1:])):
            out.writerow((ids[robot], k, j, repr(float(t0)), repr(float(t1)),
                          *(repr(float(x)) for x in c.reshape(-1))))
    return buf.getvalue()


def rounds_csv(trace: Trace) -> str:
    """One row per planning round; ``solve_ms`` is wall-clock time, the one
    column that differs between two runs of the same scenario and seed."""
    ids = [str(i) for i in trace.ids]
    buf = io.StringIO()
    out = _csv_writer(buf, ids)
    out.writerow(RoundLog.COLUMNS)
    out.writerows((ids[robot], k, f"{t0:.6f}", f"{t1:.6f}", status, waited, missing, f"{ms:.3f}",
                   its, f"{viol:.3g}", avoid, near, overrun,
                   *(" ".join(ids[j] for j in group) for group in groups))
                  for (robot, k, t0, t1, status, waited, missing, ms, its, viol, avoid, near,
                       overrun, groups) in trace.rounds.rows)
    return buf.getvalue()


def write_run(result: Result, out: Path) -> list[Path]:
    """Write trajectories.csv, messages.csv, for the planning algorithms
    rounds.csv, scenario.yaml (the resolved scenario: running it repeats the
    run) and summary.json into ``out``.

    Adds ``provenance`` to ``result.summary`` first, so that what the caller
    prints is what summary.json holds.
    """
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "trajectories.csv": trajectories_csv(result.trace),
        "messages.csv": messages_csv(result.trace),
    }
    if result.trace.rounds.rows:
        files["rounds.csv"] = rounds_csv(result.trace)
        files["plans.csv"] = plans_csv(result.trace)
    files["scenario.yaml"] = to_yaml(result.scenario)
    result.summary["provenance"] = collect()
    files["summary.json"] = summary_json(result.summary)  # last: its presence marks a whole run
    written = []
    for name, text in files.items():
        atomic_write(out / name, text)
        written.append(out / name)
    return written


def _fmt(x, unit: str = "", digits: int = 2) -> str:
    return "—" if x is None else f"{x:.{digits}f}{unit}"


COMPARISON_COLUMNS = (
    # (heading, how to show one summary) — the paper's columns first
    ("algorithm", lambda s: s["algorithm"]),
    ("feasible", lambda s: "yes" if s["feasible"] else "no"),
    ("travel time", lambda s: _fmt(s["travel_time_s"], " s")),
    ("comm failure", lambda s: _fmt(s["comm_failure_pct"], " %", 1)),
    ("routing failure", lambda s: _fmt(s["routing_failure_pct"], " %", 1)),
    ("min distance", lambda s: _fmt(s["min_distance_m"], " m", 3)),
    ("collisions", lambda s: str(s["collisions"])),
    ("messages", lambda s: str(s["messages_sent"])),
    ("median solve", lambda s: _fmt(s["solver"]["median_ms"], " ms")),
)


def comparison_table(summaries: list[dict]) -> str:
    """The paper's Tables 1–2 for one scenario (feasibility, travel time,
    communication failure), one row per algorithm, with our own columns."""
    rows = [[head for head, _ in COMPARISON_COLUMNS]]
    rows += [[show(s) for _, show in COMPARISON_COLUMNS] for s in summaries]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    title = f"{summaries[0]['scenario']} · seed {summaries[0]['seed']}" if summaries else ""
    lines = [title] + ["  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                 for i, (c, w) in enumerate(zip(r, widths))).rstrip()
                       for r in rows]
    lines.insert(2, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def human_summary(summary: dict) -> str:
    """A few lines a person reads after a run."""
    s = summary
    pair = s["min_distance_pair"]
    lines = [
        f"{s['scenario']} · {s['algorithm']} · seed {s['seed']}",
        f"  feasible            {'yes' if s['feasible'] else 'no'}",
        f"  travel time         {_fmt(s['travel_time_s'], ' s')}",
        f"  comm failure        {_fmt(s['comm_failure_pct'], ' %', 1)}",
        f"  routing failure     {_fmt(s['routing_failure_pct'], ' %', 1)}",
        f"  min distance        {_fmt(s['min_distance_m'], ' m', 3)}"
        + (f" (robots {pair[0]} and {pair[1]} at t = {s['min_distance_t']:.2f} s)" if pair else ""),
        f"  collisions          {s['collisions']}",
        f"  max speed / accel   {_fmt(s['max_speed'], ' m/s')} / {_fmt(s['max_accel'], ' m/s²')}",
        f"  messages            {s['messages_sent']} sent, {s['messages_delivered']} delivered, "
        f"{s['messages_lost']} lost",
    ]
    if s["solver"]["solves"]:
        sv = s["solver"]
        lines.append(f"  solver              {sv['solves']} solves, median {_fmt(sv['median_ms'], ' ms')}, "
                     f"p90 {_fmt(sv['p90_ms'], ' ms')}, {sv['failures']} failed, "
                     f"{sv['stale_rounds']} stale rounds")
    unarrived = [r["id"] for r in s["robots"] if r["arrival_s"] is None]
    if unarrived:
        lines.append(f"  not arrived         {', '.join(map(str, unarrived))}")
    live = s.get("live")
    if live:
        dropped = sum(live["dropped"].values())
        lines.append(f"  live                x{live['speed']:g}, latency median "
                     f"{_fmt(live['latency_median_ms'], ' ms')}, p99 "
                     f"{_fmt(live['latency_p99_ms'], ' ms')} (simulated), {live['overruns']} "
                     f"overruns, {dropped} datagrams dropped"
                     + (", interrupted" if live["interrupted"] else ""))
    return "\n".join(lines)
