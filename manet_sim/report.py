"""Turn a Result into files and a human summary (SPEC §6).

Files are written to a temporary name in the target folder and moved into
place, so a crash never leaves a half-written trace behind.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from .pipeline import Result
from .trace import NO_ACCESS, NO_LAYER, RoundLog, Trace

TRAJECTORY_COLUMNS = ("t", "robot", "x", "y", "vx", "vy", "ax", "ay", "layer", "access",
                      "update", "alive")
MESSAGE_COLUMNS = ("id", "t_send", "t_deliver", "kind", "src", "dst", "status")


def atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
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


def trajectories_csv(trace: Trace) -> str:
    ids = [str(i) for i in trace.ids]
    lines = [",".join(TRAJECTORY_COLUMNS)]
    for k, t in enumerate(trace.t.tolist()):
        p, v, a = trace.pos[k].tolist(), trace.vel[k].tolist(), trace.acc[k].tolist()
        layer, access = trace.layer[k].tolist(), trace.access[k].tolist()
        update, alive = trace.update[k].tolist(), trace.alive[k].tolist()
        for i, rid in enumerate(ids):
            lay = "" if layer[i] == NO_LAYER else str(layer[i])
            acc = "" if access[i] == NO_ACCESS else ids[access[i]]
            upd = "" if update[i] < 0 else str(update[i])
            lines.append(f"{t:.6f},{rid},{p[i][0]:.6f},{p[i][1]:.6f},{v[i][0]:.6f},{v[i][1]:.6f},"
                         f"{a[i][0]:.6f},{a[i][1]:.6f},{lay},{acc},{upd},{int(alive[i])}")
    return "\n".join(lines) + "\n"


def messages_csv(trace: Trace) -> str:
    ids = [str(i) for i in trace.ids]
    t_end = trace.t_end
    lines = [",".join(MESSAGE_COLUMNS)]
    for m, t_send, t_deliver, kind, src, dst, lost in trace.messages.rows():
        if dst is None:
            lines.append(f"{m},{t_send:.9f},,{kind},{ids[src]},,unheard")
            continue
        status = "lost" if lost else ("delivered" if t_deliver <= t_end else "in_flight")
        when = "" if lost else f"{t_deliver:.9f}"
        lines.append(f"{m},{t_send:.9f},{when},{kind},{ids[src]},{ids[dst]},{status}")
    return "\n".join(lines) + "\n"


def rounds_csv(trace: Trace) -> str:
    """One row per planning round; ``solve_ms`` is wall-clock time, the one
    column that differs between two runs of the same scenario and seed."""
    ids = [str(i) for i in trace.ids]
    lines = [",".join(RoundLog.COLUMNS)]
    for (robot, k, t0, t1, status, waited, missing, ms, its, viol, avoid, near) in trace.rounds.rows:
        lines.append(f"{ids[robot]},{k},{t0:.6f},{t1:.6f},{status},{waited},{missing},{ms:.3f},"
                     f"{its},{viol:.3g},{avoid},{near}")
    return "\n".join(lines) + "\n"


def write_run(result: Result, out: Path) -> list[Path]:
    """Write summary.json, trajectories.csv, messages.csv and, for the
    planning algorithms, rounds.csv into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "trajectories.csv": trajectories_csv(result.trace),
        "messages.csv": messages_csv(result.trace),
    }
    if result.trace.rounds.rows:
        files["rounds.csv"] = rounds_csv(result.trace)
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
    return "\n".join(lines)
