"""A run's output folder read back into a Trace, so its figures can be drawn
again without simulating (``manet-sim plot RUN_DIR``).

The samples come from ``trajectories.csv``; the per-robot constants (goal,
radius, ranges, limits) and the ids from ``scenario.yaml``, the resolved
scenario the run wrote. Two things the CSV does not hold are rebuilt or left
out: the acting leader of each sample is derived from the layers (see
acting_leaders), and only the ``update`` part of the routing stamps is known
(term and precedence read -1). Messages and rounds are not read back: the
figures do not need them.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .scenario.model import Scenario
from .trace import NO_ACCESS, NO_LAYER, Trace

SCENARIO_FILE = "scenario.yaml"
TRAJECTORIES_FILE = "trajectories.csv"
REQUIRED = ("t", "robot", "x", "y", "vx", "vy", "ax", "ay", "layer", "access")


class RunFolderError(ValueError):
    """The folder does not hold a readable run (one line, naming the file)."""


def read_run(out: Path) -> tuple[Scenario, Trace]:
    """The scenario and the trace of the run in ``out``. Raises
    RunFolderError for a missing or malformed file, ScenarioError for a bad
    scenario.yaml."""
    from .scenario import load_scenario
    out = Path(out)
    path = out / SCENARIO_FILE
    if not path.is_file():
        raise RunFolderError(f"{out}: no {SCENARIO_FILE} (the resolved scenario of the run); "
                             "cannot rebuild the robots' goals, sizes and ranges without it")
    scenario = load_scenario(path)
    return scenario, _read_samples(out / TRAJECTORIES_FILE, scenario)


def read_trace(out: Path) -> Trace:
    """The trace of the run in ``out`` (see read_run)."""
    return read_run(out)[1]


def _read_samples(path: Path, scenario: Scenario) -> Trace:
    ids = scenario.ids
    n = len(ids)
    index_of = {str(rid): i for i, rid in enumerate(ids)}
    if not path.is_file():
        raise RunFolderError(f"{path}: no such file")
    times: list[float] = []
    columns = {name: [] for name in ("x", "y", "vx", "vy", "ax", "ay")}
    layer, access, update, alive = [], [], [], []
    seen: list[set] = []
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REQUIRED if c not in (reader.fieldnames or ())]
        if missing:
            raise RunFolderError(f"{path}: missing column(s) {', '.join(missing)}")
        current = None
        for row in reader:
            line = reader.line_num
            try:
                if row["t"] != current:  # a new sample: one row per robot follows
                    if seen and len(seen[-1]) != n:
                        raise RunFolderError(f"{path}:{line - 1}: sample t = {current} has "
                                             f"{len(seen[-1])} robots, expected {n}")
                    current = row["t"]
                    times.append(float(current))
                    for name in columns:
                        columns[name].append(np.full(n, np.nan))
                    layer.append(np.full(n, NO_LAYER, np.int64))
                    access.append(np.full(n, NO_ACCESS, np.int64))
                    update.append(np.full(n, -1, np.int64))
                    alive.append(np.ones(n, bool))
                    seen.append(set())
                i = index_of.get(row["robot"])
                if i is None:
                    raise RunFolderError(f"{path}:{line}: robot {row['robot']!r} is not in "
                                         f"{SCENARIO_FILE}")
                if i in seen[-1]:
                    raise RunFolderError(f"{path}:{line}: robot {row['robot']!r} twice at "
                                         f"t = {current}")
                seen[-1].add(i)
                for name, values in columns.items():
                    values[-1][i] = float(row[name])
                if row["layer"]:
                    layer[-1][i] = int(row["layer"])
                if row["access"]:
                    if row["access"] not in index_of:
                        raise RunFolderError(f"{path}:{line}: access robot {row['access']!r} "
                                             f"is not in {SCENARIO_FILE}")
                    access[-1][i] = index_of[row["access"]]
                if row.get("update"):
                    update[-1][i] = int(row["update"])
                if row.get("alive"):
                    alive[-1][i] = row["alive"] not in ("0", "false", "False")
            except RunFolderError:
                raise
            except (ValueError, TypeError) as exc:  # a cell that is not a number, a short row
                raise RunFolderError(f"{path}:{line}: cannot read the row ({exc})") from None
    if not times:
        raise RunFolderError(f"{path}: no samples")
    if len(seen[-1]) != n:
        raise RunFolderError(f"{path}: sample t = {current} has {len(seen[-1])} robots, "
                             f"expected {n}")

    def pairs(a: str, b: str) -> np.ndarray:
        return np.stack([np.stack(columns[a]), np.stack(columns[b])], axis=2)  # (K, N, 2)

    layer_a, alive_a, update_a = np.stack(layer), np.stack(alive), np.stack(update)
    stamp = np.full(layer_a.shape + (3,), -1, np.int64)
    stamp[..., 1] = update_a
    robots = scenario.robots
    return Trace(
        ids=ids, t=np.array(times), pos=pairs("x", "y"), vel=pairs("vx", "vy"),
        acc=pairs("ax", "ay"), layer=layer_a, access=np.stack(access), stamp=stamp,
        alive=alive_a, leader=acting_leaders(layer_a, alive_a, update_a, scenario.leader_index),
        goal=np.array([r.goal for r in robots], float),
        radius=np.array([r.params.radius for r in robots]),
        comm_range=np.array([r.params.comm_range for r in robots]),
        max_speed=np.array([r.params.max_speed for r in robots]),
        max_accel=np.array([r.params.max_accel for r in robots]),
        goal_tolerance=scenario.goal_tolerance, t_max=scenario.time.t_max)


def acting_leaders(layer: np.ndarray, alive: np.ndarray, update: np.ndarray,
                   designated: int) -> np.ndarray:
    """(K,) the acting leader per sample, as the routing table picks it but
    from what the CSV holds: among the live robots at layer 0, the newest
    update, a tie to the robot placed first in the team's order counting from
    the designated leader (the term and precedence of the stamps are not in
    the CSV); the previous sample's when no robot is at layer 0."""
    n = layer.shape[1]
    place = (np.arange(n) - designated) % n  # the precedence each robot would lead with
    out = np.empty(len(layer), np.int64)
    current = designated
    for k in range(len(layer)):
        candidates = np.flatnonzero((layer[k] == 0) & alive[k])
        if len(candidates):
            current = int(max(candidates, key=lambda i: (update[k, i], -place[i])))
        out[k] = current
    return out
