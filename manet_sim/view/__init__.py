"""The interactive replay of a run: one self-contained ``view.html``.

``write_view(run_dir)`` reads the run folder (trajectories.csv and
scenario.yaml through ``run_folder``, and messages.csv, rounds.csv,
plans.csv, summary.json when present), packs what the page draws into one
JSON object (arrays as base64 of little-endian float32 or int16, so that
the page stays small and parses fast) and writes it into ``page.html``,
which holds the page's CSS and JavaScript: no network access when viewed.
What the page shows is in docs/viewer.md.
"""

from __future__ import annotations

import base64
import csv
import json
from importlib import resources
from pathlib import Path

import numpy as np

from ..metrics import disconnected
from ..run_folder import read_run
from ..scenario.errors import ScenarioError

VIEW_FILE = "view.html"
PLANS_FILE = "plans.csv"
COEFS = ("c0x", "c0y", "c1x", "c1y", "c2x", "c2y", "c3x", "c3y")
KINDS = ("BEACON", "SYNC", "PLAN")
STATUSES = ("ok", "relaxed", "kept", "blocked", "rest", "fallback", "braking", "failed")
MARK = "/*RUN-DATA*/"


class ViewError(ValueError):
    """The folder cannot be made into a page (one line, naming the file)."""


def _b64(array: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def _rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def plans_by_robot(path: Path, ids: list[str]) -> list[list[tuple]]:
    """plans.csv per robot, in order: (breaks (M + 1,), coefs (M, 4, 2), round)."""
    index = {rid: i for i, rid in enumerate(ids)}
    grouped: dict[tuple, list] = {}
    for r in _rows(path):
        key = (index[r["robot"]], int(r["round"]))
        entry = grouped.setdefault(key, [[float(r["t_start"])], []])
        entry[0].append(float(r["t_end"]))
        entry[1].append([float(r[c]) for c in COEFS])
    out: list[list[tuple]] = [[] for _ in ids]
    for (i, k), (breaks, coefs) in grouped.items():
        out[i].append((np.array(breaks), np.array(coefs).reshape(-1, 4, 2), k))
    for robot_plans in out:
        robot_plans.sort(key=lambda p: (p[0][0], p[2]))
    return out


def page_data(run_dir: Path) -> dict:
    """What the page needs of the run in ``run_dir``, as plain JSON values."""
    run_dir = Path(run_dir)
    try:
        scenario, trace = read_run(run_dir)
    except ScenarioError as exc:
        raise ViewError(f"{run_dir}: scenario.yaml: {exc.problems[0]}") from None
    ids = [str(i) for i in trace.ids]
    index = {rid: i for i, rid in enumerate(ids)}
    n, k = len(ids), len(trace.t)

    def idx(text: str) -> list[int]:
        return [index[x] for x in text.split() if x in index]

    # per sample: how many robots had no path to the leader, and the least
    # distance between two robots less their radii
    cut = disconnected(trace, np.arange(k)).sum(axis=1) if n > 1 else np.zeros(k)
    if n > 1:
        i, j = np.triu_indices(n, 1)
        gap = np.hypot(*(trace.pos[:, i] - trace.pos[:, j]).transpose(2, 0, 1))
        least = (gap - (trace.radius[i] + trace.radius[j])[None]).min(axis=1)
    else:
        least = np.full(k, np.nan)

    deliveries = [r for r in _rows(run_dir / "messages.csv") if r.get("status") == "delivered"]
    msg = {
        "t": _b64([float(r["t_deliver"]) for r in deliveries], "<f4"),
        "src": _b64([index[r["src"]] for r in deliveries], "<i2"),
        "dst": _b64([index[r["dst"]] for r in deliveries], "<i2"),
        "kind": _b64([KINDS.index(r["kind"]) if r["kind"] in KINDS else -1
                      for r in deliveries], "<i2"),
    }
    rounds: list[list] = [[] for _ in range(n)]
    for r in _rows(run_dir / "rounds.csv"):
        rounds[index[r["robot"]]].append([
            int(r["round"]), float(r["t_start"]), float(r["t_ready"]), r["status"],
            idx(r.get("waited_ids", "")), idx(r.get("missing_ids", "")),
            idx(r.get("avoided_ids", "")), idx(r.get("near_ids", ""))])
    plan_data = [[[k_, _b64(breaks, "<f8"), _b64(coefs, "<f4")]
                  for breaks, coefs, k_ in robot_plans]
                 for robot_plans in plans_by_robot(run_dir / PLANS_FILE, ids)]
    summary = {}
    path = run_dir / "summary.json"
    if path.is_file():
        s = json.loads(path.read_text(encoding="utf-8"))
        for key in ("scenario", "algorithm", "seed", "feasible", "travel_time_s",
                    "comm_failure_pct", "routing_failure_pct", "min_distance_m", "collisions",
                    "messages_sent", "messages_delivered", "messages_lost"):
            summary[key] = s.get(key)
        summary["solver"] = s.get("solver")
        if "live" in s:
            summary["live"] = {key: s["live"][key] for key in ("speed", "overruns",
                                                                "latency_median_ms")}
    return {
        "name": scenario.name, "algorithm": scenario.algorithm, "ids": ids, "n": n, "k": k,
        "t": _b64(trace.t, "<f8"), "pos": _b64(trace.pos, "<f4"),
        "layer": _b64(trace.layer, "<i2"), "access": _b64(trace.access, "<i2"),
        "alive": _b64(trace.alive, "<i2"),
        "goal": trace.goal.tolist(), "radius": trace.radius.tolist(),
        "range": trace.comm_range.tolist(), "leader": ids.index(str(scenario.leader)),
        "cut": _b64(cut, "<i2"), "least": _b64(least, "<f4"),
        "messages": msg, "rounds": rounds, "plans": plan_data, "summary": summary,
        "statuses": list(STATUSES),
    }


def render(data: dict) -> str:
    template = resources.files(__package__).joinpath("page.html").read_text(encoding="utf-8")
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return template.replace(MARK, blob)


def write_view(run_dir: Path, out: Path | None = None) -> Path:
    """Write ``run_dir``/view.html (or ``out``); returns its path."""
    from ..report import atomic_write
    run_dir = Path(run_dir)
    target = Path(out) if out is not None else run_dir / VIEW_FILE
    atomic_write(target, render(page_data(run_dir)))
    return target
