"""Check a parsed document against the model and build a Scenario.

Every problem is collected with its location, so one run of the loader
reports all the errors of a file at once. Structural errors (types, unknown
or missing keys) come first; the physical checks of SPEC §2 run only on a
structurally sound document, since they need whole numbers to compare.
"""

from __future__ import annotations

import math
import typing
from dataclasses import MISSING, fields, is_dataclass
from os import PathLike

import numpy as np
from scipy.spatial import cKDTree

from .errors import Path, Problem, ScenarioError, dotted
from .model import (
    ALGORITHMS,
    DELAY_MODELS,
    EVENT_ACTIONS,
    MAX_ROBOTS,
    JITTER_MODELS,
    DelayModel,
    Event,
    JitterModel,
    Robot,
    RobotId,
    RobotParams,
    Scenario,
    UniformDelay,
    Vec2,
)
from .layouts import Layout, generate
from .yaml_source import Document, Refused, read_document

MAX_LISTED = 20  # problems of one kind listed before the rest are summarised


def load_scenario(source: "str | PathLike | dict") -> Scenario:
    """Load and check a scenario from a YAML file path or a plain dict.

    Raises ScenarioError listing every problem found (file:line:column: key:
    what was expected, what was found).
    """
    if isinstance(source, dict):
        doc = Document("<dict>", source)
    else:
        doc = read_document(str(source))
    return build_scenario(doc)


def build_scenario(doc: Document) -> Scenario:
    reader = _Reader(doc)
    scenario = reader.scenario()
    if doc.problems or reader.problems:
        raise ScenarioError(sorted(doc.problems + reader.problems, key=_by_place))
    problems = physical_checks(scenario, doc)
    if problems:
        raise ScenarioError(sorted(problems, key=_by_place))
    return scenario


def _by_place(p: Problem) -> tuple[int, int]:
    return (p.line or 0, p.column or 0)


def describe(value: object) -> str:
    """How a found value is named in a message."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        text = repr(value)
        return text if len(text) <= 24 else text[:20] + "..."
    if isinstance(value, str):
        text = value if len(value) <= 30 else value[:27] + "..."
        return f"the text {text!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


class _Reader:
    def __init__(self, doc: Document):
        self.doc = doc
        self.problems: list[Problem] = []

    def fail(self, path: Path, message: str, *, at_key: bool = False) -> None:
        self.problems.append(self.doc.problem(path, message, at_key=at_key))

    def missing(self, path: Path, name: str) -> None:
        """A required key is absent: name it, locate its parent mapping."""
        line, col = self.doc.where(path, at_key=True)
        self.problems.append(Problem(self.doc.source, line, col, dotted(path + (name,)),
                                     "missing required key"))

    # --- scalars ----------------------------------------------------------

    def number(self, value, path: Path) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, f"expected a number, got {describe(value)}")
            return None
        try:
            x = float(value)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x) or abs(x) > 1e12:
            self.fail(path, f"expected a finite number of sensible size, got {describe(value)}")
            return None
        return x

    def integer(self, value, path: Path) -> int | None:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {describe(value)}")
            return None
        if abs(value) >= 2**63:
            self.fail(path, f"expected an integer below 2**63, got {describe(value)}")
            return None
        return value

    def text(self, value, path: Path) -> str | None:
        if not isinstance(value, str):
            self.fail(path, f"expected text, got {describe(value)}")
            return None
        return value

    def robot_id(self, value, path: Path) -> RobotId | None:
        if isinstance(value, bool) or not isinstance(value, (int, str)) or value == "":
            self.fail(path, f"expected an integer or a non-empty name, got {describe(value)}")
            return None
        return value

    def vec2(self, value, path: Path) -> Vec2 | None:
        if not isinstance(value, list):
            self.fail(path, f"expected 2 numbers [x, y], got {describe(value)}")
            return None
        if len(value) != 2:
            self.fail(path, f"expected 2 numbers, got {len(value)}")
            return None
        xs = [self.number(v, path + (i,)) for i, v in enumerate(value)]
        if any(x is None for x in xs):
            return None
        return (xs[0], xs[1])

    # --- sections ---------------------------------------------------------

    def mapping(self, value, path: Path, allowed: list[str]) -> dict | None:
        if not isinstance(value, dict):
            self.fail(path, f"expected a mapping, got {describe(value)}")
            return None
        for k in value:
            if k not in allowed:
                hint = ", ".join(allowed)
                self.fail(path + (k,), f"unknown key; expected one of: {hint}", at_key=True)
        return value

    def value(self, hint, value, path: Path, default=None):
        if hint is float:
            return self.number(value, path)
        if hint is int:
            return self.integer(value, path)
        if hint is str:
            return self.text(value, path)
        if hint == RobotId:
            return self.robot_id(value, path)
        if hint == Vec2:
            return self.vec2(value, path)
        if hint == DelayModel:
            return self.modelled(value, path, DELAY_MODELS)
        if hint == JitterModel:
            return self.modelled(value, path, JITTER_MODELS)
        if is_dataclass(hint):
            return self.section(hint, value, path, default)
        raise TypeError(f"no reader for {hint!r}")

    def section(self, cls, data, path: Path, defaults=None, *, skip=(), extra_allowed=()):
        """Read the mapping ``data`` into ``cls``; missing keys take the field
        default, or the matching attribute of ``defaults`` when given."""
        hints = typing.get_type_hints(cls)
        own = [f for f in fields(cls) if f.name not in skip and not f.metadata.get("internal")]
        data = self.mapping(data, path, [f.name for f in own] + list(extra_allowed))
        if data is None:
            return None
        values = {}
        ok = True
        for f in own:
            if f.name in data:
                got = self.value(hints[f.name], data[f.name], path + (f.name,),
                                 getattr(defaults, f.name, None))
                if got is None:
                    ok = False
                    continue
                check = f.metadata.get("check")
                message = check(got) if check and not is_dataclass(got) else None
                if message:
                    self.fail(path + (f.name,), f"{message}, got {describe(got)}")
                    ok = False
                    continue
                values[f.name] = got
            elif f.metadata.get("required"):
                self.missing(path, f.name)
                ok = False
            elif defaults is not None:
                values[f.name] = getattr(defaults, f.name)
            elif f.default is MISSING and f.default_factory is not MISSING:
                values[f.name] = f.default_factory()
        return cls(**values) if ok else None

    def modelled(self, value, path: Path, models: dict):
        """A mapping whose 'model' key picks the dataclass that reads the rest."""
        if not isinstance(value, dict):
            self.fail(path, f"expected a mapping with 'model', got {describe(value)}")
            return None
        model = value.get("model")
        if not isinstance(model, str) or model not in models:
            where = path + ("model",) if "model" in value else path
            names = ", ".join(models)
            self.fail(where, f"expected a {path[-1]} model ({names}), got {describe(model)}",
                      at_key="model" not in value)
            return None
        got = self.section(models[model], value, path, extra_allowed=("model",))
        if isinstance(got, UniformDelay) and got.low > got.high:
            self.fail(path + ("high",), f"expected at least low ({got.low:g}), got {got.high:g}")
            return None
        return got

    def robots(self, value, path: Path, defaults: RobotParams | None):
        if isinstance(value, Refused):
            return None  # too long to read; the parser said so
        if isinstance(value, dict):
            return self.generated(value, path, defaults)
        if not isinstance(value, list):
            self.fail(path, f"expected a list of robot entries or a mapping with 'generate', "
                      f"got {describe(value)}")
            return None
        if not value:
            self.fail(path, "expected at least one robot, got an empty list")
            return None
        if len(value) > MAX_ROBOTS:
            self.fail(path, f"expected at most {MAX_ROBOTS} robots, got {len(value)}; refused")
            return None
        base = defaults or RobotParams()
        param_keys = [f.name for f in fields(RobotParams)]
        out = []
        for i, entry in enumerate(value):
            here = path + (i,)
            robot = self.section(Robot, entry, here, skip=("params",), extra_allowed=param_keys)
            params = self.section(RobotParams, {k: v for k, v in entry.items() if k in param_keys},
                                  here, base) if isinstance(entry, dict) else None
            if robot is not None and params is not None:
                out.append(Robot(robot.id, robot.start, robot.goal, params))
        if len(out) != len(value):
            return None
        seen: dict = {}
        kinds = {type(r.id) for r in out}
        if len(kinds) > 1:
            self.fail(path, "expected robot ids all integers or all names, got a mix")
            return None
        for i, r in enumerate(out):
            if r.id in seen:
                self.fail(path + (i, "id"), f"expected a unique id, got {r.id!r} again "
                          f"(first at robots[{seen[r.id]}])")
            seen.setdefault(r.id, i)
        return tuple(out)

    def generated(self, value: dict, path: Path, defaults: RobotParams | None):
        layout = self.section(Layout, value, path)
        if layout is None:
            return None
        starts, goals = generate(layout)
        params = defaults or RobotParams()
        return tuple(Robot(i + 1, s, g, params) for i, (s, g) in enumerate(zip(starts, goals)))

    def events(self, value, path: Path):
        if not isinstance(value, list):
            self.fail(path, f"expected a list of events, got {describe(value)}")
            return None
        out = []
        for i, entry in enumerate(value):
            here = path + (i,)
            if self.mapping(entry, here, ["t", *EVENT_ACTIONS]) is None:
                continue
            actions = [a for a in EVENT_ACTIONS if a in entry]
            if len(actions) != 1:
                self.fail(here, f"expected 't' and exactly one of {', '.join(EVENT_ACTIONS)}, "
                          f"got {len(actions)} of them", at_key=True)
                continue
            if "t" not in entry:
                self.missing(here, "t")
                continue
            t = self.number(entry["t"], here + ("t",))
            rid = self.robot_id(entry[actions[0]], here + (actions[0],))
            if t is not None and t < 0:
                self.fail(here + ("t",), f"expected a time >= 0, got {t:g}")
            elif t is not None and rid is not None:
                out.append(Event(t, actions[0], rid))
        return tuple(out) if len(out) == len(value) else None

    def scenario(self) -> Scenario | None:
        data = self.doc.data
        top = [f.name for f in fields(Scenario) if not f.metadata.get("internal")]
        if self.mapping(data, (), top) is None:
            return None
        hints = typing.get_type_hints(Scenario)
        values: dict = {"source": self.doc.source}
        for f in fields(Scenario):
            if f.metadata.get("internal") or f.name in ("robots", "events"):
                continue
            if f.name in data:
                values[f.name] = self.value(hints[f.name], data[f.name], (f.name,))
                check = f.metadata.get("check")
                got = values[f.name]
                if got is not None and check and not is_dataclass(got) and check(got):
                    self.fail((f.name,), f"{check(got)}, got {describe(got)}")
                    values[f.name] = None
            elif f.metadata.get("required"):
                self.missing((), f.name)
                values[f.name] = None
        if "robots" in data:
            values["robots"] = self.robots(data["robots"], ("robots",),
                                           values.get("robot_defaults"))
        else:
            self.missing((), "robots")
        if "events" in data:
            values["events"] = self.events(data["events"], ("events",))
        algorithm = values.get("algorithm")
        if algorithm is not None and algorithm not in ALGORITHMS:
            self.fail(("algorithm",), f"expected one of {', '.join(ALGORITHMS)}, "
                      f"got {describe(algorithm)}")
        robots, leader = values.get("robots"), values.get("leader")
        if robots:
            ids = {r.id for r in robots}
            if leader is not None and leader not in ids:
                self.fail(("leader",), f"expected the id of a robot ({_some_ids(robots)}), "
                          f"got {leader!r}")
            for i, ev in enumerate(values.get("events") or ()):
                if ev.robot not in ids:
                    self.fail(("events", i, ev.action), f"expected the id of a robot "
                              f"({_some_ids(robots)}), got {ev.robot!r}")
        if self.problems:
            return None
        return Scenario(**values)


def _some_ids(robots) -> str:
    return ", ".join(repr(r.id) for r in robots[:8]) + (" ..." if len(robots) > 8 else "")


# --- physical checks (SPEC §2) ---------------------------------------------


def _param_path(doc: Document, i: int, name: str) -> Path:
    """Where robot i's parameter came from: its own entry or robot_defaults."""
    try:
        overridden = name in doc.data["robots"][i]
    except (KeyError, IndexError, TypeError):
        overridden = False
    return ("robots", i, name) if overridden else ("robot_defaults", name)


def physical_checks(scenario: Scenario, doc: Document) -> list[Problem]:
    problems: list[Problem] = []
    t = scenario.time
    if t.Tc > t.Tp:
        problems.append(doc.problem(("time", "Tc"), f"expected at most Tp ({t.Tp:g}), got {t.Tc:g}"))
    if scenario.planner.compute_time >= t.Tc:
        problems.append(doc.problem(("planner", "compute_time"),
                                    f"expected less than Tc ({t.Tc:g}), "
                                    f"got {scenario.planner.compute_time:g}"))
    pl = scenario.planner
    if (pl.plan_copies - 1) * pl.copy_gap >= pl.wait_fraction * t.Tc:
        problems.append(doc.problem(("planner", "copy_gap"),
                                    f"expected the last copy of a PLAN within the wait "
                                    f"(plan_copies - 1) * copy_gap < wait_fraction * Tc "
                                    f"({pl.wait_fraction * t.Tc:g} s), got {pl.copy_gap:g}"))
    r = scenario.routing
    if r.election <= r.timeout:
        problems.append(doc.problem(("routing", "election"),
                                    f"expected more than routing.timeout ({r.timeout:g}), "
                                    f"got {r.election:g}"))
    for i, ev in enumerate(scenario.events):
        if ev.t > t.t_max:
            problems.append(doc.problem(("events", i, "t"),
                                        f"expected a time within t_max ({t.t_max:g}), got {ev.t:g}"))

    robots = scenario.robots
    radius = np.array([r.params.radius for r in robots])
    rbar = np.array([r.params.comm_range for r in robots])
    n = len(robots)
    if n > 1:
        # Rbar_n must exceed R_n + R_j for every other j: compare with the
        # largest other radius (the largest overall, or the second largest for
        # the robot that holds it).
        order = np.argsort(radius)
        other_max = np.full(n, radius[order[-1]])
        other_max[order[-1]] = radius[order[-2]]
        bad = np.flatnonzero(rbar <= radius + other_max)
        reported: set = set()
        for i in bad:
            path = _param_path(doc, int(i), "comm_range")
            if path in reported:
                continue
            reported.add(path)
            need = radius[i] + other_max[i]
            problems.append(doc.problem(path, f"expected more than the radius sum {need:g} "
                                              f"(robot {robots[i].id!r} and its largest "
                                              f"neighbour), got {rbar[i]:g}"))
        for what in ("start", "goal"):
            problems.extend(_overlaps(scenario, doc, what, radius))
    return problems


def _overlaps(scenario: Scenario, doc: Document, what: str, radius: np.ndarray) -> list[Problem]:
    pts = np.array([getattr(r, what) for r in scenario.robots])
    tree = cKDTree(pts)
    pairs = tree.query_pairs(2 * radius.max(), output_type="ndarray")
    if len(pairs) == 0:
        return []
    i, j = pairs[:, 0], pairs[:, 1]
    dist = np.hypot(*(pts[i] - pts[j]).T)
    need = radius[i] + radius[j]
    bad = np.flatnonzero(dist < need)
    bad = bad[np.lexsort((i[bad], j[bad]))]
    out = []
    for k in bad[:MAX_LISTED]:
        a, b = sorted((int(i[k]), int(j[k])))
        ra, _rb = scenario.robots[a], scenario.robots[b]
        out.append(doc.problem(("robots", b, what),
                               f"expected at least {need[k]:g} m from robots[{a}] "
                               f"(id {ra.id!r}), got {dist[k]:.4g} m"))
    if len(bad) > MAX_LISTED:
        out.append(doc.problem(("robots",), f"{len(bad) - MAX_LISTED} more overlapping {what}s"))
    return out
