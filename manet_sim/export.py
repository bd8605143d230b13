"""A run folder as MCAP with Foxglove's schemas (``manet-sim export RUN_DIR
--mcap FILE``), which Foxglove and Lichtblick open with no plug-in.

Topics, one message per trace sample unless said otherwise, log time the
simulated time (nanoseconds; t = 0 is the epoch, so the start-up round
before it is left out):

* ``/scene`` (``foxglove.SceneUpdate``): one entity per robot (a sphere of
  its safety radius, coloured by routing layer, white when failed, and its
  id), ``links`` (radio links in range), ``access`` (each robot to its
  access robot) and ``plans`` (each robot's plan ahead of it);
* ``/goals`` (``foxglove.SceneUpdate``, once): the goals;
* ``/routing`` (JSON): per robot its layer, access robot and whether it is up;
* ``/rounds`` (JSON, one message per planning round at its t_ready): status,
  and the robots waited for, missing, avoided and stayed near.

Written with Foxglove's own SDK (``foxglove-sdk``, the ``view`` extra).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .core.trajectory import Trajectory
from .run_folder import read_run
from .view import PLANS_FILE, plans_by_robot

PALETTE = [(0.90, 0.49, 0.13), (0.15, 0.68, 0.38), (0.16, 0.50, 0.73), (0.56, 0.27, 0.68),
           (0.75, 0.22, 0.17), (0.09, 0.63, 0.52), (0.83, 0.33, 0.0), (0.17, 0.24, 0.31)]
ROUTING_SCHEMA = {
    "type": "object",
    "properties": {"t": {"type": "number"},
                   "robots": {"type": "array", "items": {"type": "object", "properties": {
                       "id": {"type": "string"}, "layer": {"type": ["integer", "null"]},
                       "access": {"type": ["string", "null"]}, "up": {"type": "boolean"}}}}}}
ROUNDS_SCHEMA = {
    "type": "object",
    "properties": {k: {"type": t} for k, t in (
        ("robot", "string"), ("round", "integer"), ("t_start", "number"), ("t_ready", "number"),
        ("status", "string"), ("waited", "array"), ("missing", "array"), ("avoided", "array"),
        ("near", "array"))}}


class ExportError(ValueError):
    """The export cannot be written (one line)."""


def _ns(t: float) -> int:
    return int(round(t * 1e9))


def export_mcap(run_dir: Path, path: Path) -> int:
    """Write the run in ``run_dir`` to ``path``; returns the messages written."""
    try:
        import foxglove
        from foxglove.channels import SceneUpdateChannel
        from foxglove import messages as fm
    except ImportError:
        raise ExportError("export needs Foxglove's SDK: pip install -e '.[view]'") from None
    run_dir, path = Path(run_dir), Path(path)
    scenario, trace = read_run(run_dir)
    ids = [str(i) for i in trace.ids]
    n = len(ids)
    plans = [[Trajectory(breaks, coefs) for breaks, coefs, _ in robot_plans]
             for robot_plans in plans_by_robot(run_dir / PLANS_FILE, ids)]
    rounds = []
    rounds_path = run_dir / "rounds.csv"
    if rounds_path.is_file():
        with rounds_path.open(newline="", encoding="utf-8") as fh:
            rounds = sorted(csv.DictReader(fh), key=lambda r: float(r["t_ready"]))

    def point(x, y, z=0.0):
        return fm.Point3(x=float(x), y=float(y), z=float(z))

    def pose(x, y, z=0.0):
        return fm.Pose(position=fm.Vector3(x=float(x), y=float(y), z=float(z)),
                       orientation=fm.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))

    def colour(layer: int, up: bool):
        if not up:
            return fm.Color(r=1.0, g=1.0, b=1.0, a=1.0)
        if layer < 0 or layer >= n:
            return fm.Color(r=0.4, g=0.4, b=0.4, a=0.9)
        r, g, b = PALETTE[layer % len(PALETTE)]
        return fm.Color(r=r, g=g, b=b, a=0.9)

    def lines(kind, pts, rgba, thickness=0.02):
        return fm.LinePrimitive(type=kind, pose=pose(0, 0), thickness=thickness,
                                scale_invariant=False, points=pts, color=fm.Color(
                                    r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]))

    written = 0
    ctx = foxglove.Context()
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = foxglove.open_mcap(str(path), allow_overwrite=True, context=ctx)
    try:
        scene = SceneUpdateChannel("/scene", context=ctx)
        goals = SceneUpdateChannel("/goals", context=ctx)
        def json_schema(name, schema):
            return foxglove.Schema(name=name, encoding="jsonschema",
                                   data=json.dumps(schema).encode())
        routing = foxglove.Channel("/routing", message_encoding="json", context=ctx,
                                   schema=json_schema("manet_sim.Routing", ROUTING_SCHEMA))
        round_log = foxglove.Channel("/rounds", message_encoding="json", context=ctx,
                                     schema=json_schema("manet_sim.Round", ROUNDS_SCHEMA))
        start = int(np.searchsorted(trace.t, 0.0))
        stamp0 = fm.Timestamp(sec=0, nsec=0)
        goals.log(fm.SceneUpdate(entities=[fm.SceneEntity(
            timestamp=stamp0, frame_id="world", id="goals", frame_locked=False,
            cubes=[fm.CubePrimitive(pose=pose(g[0], g[1]), size=fm.Vector3(x=0.1, y=0.1, z=0.01),
                                    color=fm.Color(r=0.5, g=0.5, b=0.5, a=0.6))
                   for g in trace.goal])]), log_time=0)
        written += 1
        step = max(1, int(round(0.05 / max(float(np.diff(trace.t[:2])[0]) if len(trace.t) > 1
                                           else 0.05, 1e-9))))
        for k in range(start, len(trace.t), step):
            t = float(trace.t[k])
            stamp = fm.Timestamp(sec=int(t), nsec=int(round((t - int(t)) * 1e9)) % 1_000_000_000)
            p = trace.pos[k]
            entities = []
            for i in range(n):
                up = bool(trace.alive[k, i])
                r = float(trace.radius[i])
                entities.append(fm.SceneEntity(
                    timestamp=stamp, frame_id="world", id=f"robot/{ids[i]}", frame_locked=False,
                    spheres=[fm.SpherePrimitive(pose=pose(p[i, 0], p[i, 1]),
                                                size=fm.Vector3(x=2 * r, y=2 * r, z=2 * r),
                                                color=colour(int(trace.layer[k, i]), up))],
                    texts=[fm.TextPrimitive(pose=pose(p[i, 0], p[i, 1], r + 0.1), billboard=True,
                                            font_size=14.0, scale_invariant=True,
                                            color=fm.Color(r=0.0, g=0.0, b=0.0, a=1.0),
                                            text=ids[i])]))
            link_pts, access_pts, plan_lines = [], [], []
            for i in range(n):
                for j in range(i + 1, n):
                    reach = min(trace.comm_range[i], trace.comm_range[j])
                    if np.hypot(*(p[i] - p[j])) <= reach and trace.alive[k, i] and trace.alive[k, j]:
                        link_pts += [point(*p[i]), point(*p[j])]
                a = int(trace.access[k, i])
                if a >= 0:
                    access_pts += [point(*p[i]), point(*p[a])]
                plan = _plan_at(plans[i], t)
                if plan is not None and plan.t_end > t:
                    ts = np.linspace(t, plan.t_end, 16)
                    plan_lines.append(lines(fm.LinePrimitiveLineType.LineStrip,
                                            [point(*q) for q in plan.positions(ts)],
                                            (0.2, 0.2, 0.2, 0.6), 0.015))
            entities.append(fm.SceneEntity(timestamp=stamp, frame_id="world", id="links",
                                           frame_locked=False, lines=[lines(
                                               fm.LinePrimitiveLineType.LineList, link_pts,
                                               (0.5, 0.5, 0.5, 0.3), 0.01)] if link_pts else []))
            entities.append(fm.SceneEntity(timestamp=stamp, frame_id="world", id="access",
                                           frame_locked=False, lines=[lines(
                                               fm.LinePrimitiveLineType.LineList, access_pts,
                                               (0.1, 0.1, 0.1, 0.9), 0.03)] if access_pts else []))
            entities.append(fm.SceneEntity(timestamp=stamp, frame_id="world", id="plans",
                                           frame_locked=False, lines=plan_lines))
            scene.log(fm.SceneUpdate(entities=entities), log_time=_ns(t))
            routing.log({"t": t, "robots": [
                {"id": ids[i],
                 "layer": None if trace.layer[k, i] < 0 else int(trace.layer[k, i]),
                 "access": None if trace.access[k, i] < 0 else ids[int(trace.access[k, i])],
                 "up": bool(trace.alive[k, i])} for i in range(n)]}, log_time=_ns(t))
            written += 2
        for r in rounds:
            t = float(r["t_ready"])
            if t < 0:
                continue
            round_log.log({"robot": r["robot"], "round": int(r["round"]),
                           "t_start": float(r["t_start"]), "t_ready": t, "status": r["status"],
                           **{key: r.get(f"{key}_ids", "").split()
                              for key in ("waited", "missing", "avoided", "near")}},
                          log_time=_ns(t))
            written += 1
    finally:
        writer.close()
    return written


def _plan_at(plans: list, t: float):
    """The newest plan that has begun by t (plans sorted by start)."""
    best = None
    for plan in plans:
        if plan.t_start <= t:
            best = plan
        else:
            break
    return best
