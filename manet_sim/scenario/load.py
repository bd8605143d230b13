"""Check a parsed document against the model and build a Scenario.

Every problem of a file comes out in one run. The reader reads what it can:
a value it cannot read is reported, replaced by its default (or a
placeholder) and its path is marked broken. The cross-field and physical
checks of SPEC §2 then run on those partial values; each skips only what
needs a broken input.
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
EVENT_ENCODED = ("t", "action", "robot")  # written {t: T, ACTION: ROBOT}; other fields as keys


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
    problems = doc.problems + reader.problems
    if scenario is not None:
        problems += cross_checks(scenario, doc, reader.broken)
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


class Broken:
    """The paths of values that could not be read (each one reported)."""

    def __init__(self) -> None:
        self.paths: set[Path] = set()
        self._held: set[Path] = set()  # every broken path and all that hold one

    def mark(self, path: Path) -> None:
        path = tuple(path)
        self.paths.add(path)
        self._held.update(path[:k] for k in range(len(path) + 1))

    def readable(self, path: Path) -> bool:
        """Neither ``path`` nor any mapping or list that holds it is broken."""
        path = tuple(path)
        return not any(path[:k] in self.paths for k in range(len(path) + 1))

    def known(self, *paths: Path) -> bool:
        """Every path was read whole: readable, and nothing inside it broken."""
        return all(self.readable(p) and tuple(p) not in self._held for p in paths)


class _Reader:
    """Reads the document into a partial Scenario: a broken value takes its
    default (a required one None) and is marked in ``broken``."""

    def __init__(self, doc: Document):
        self.doc = doc
        self.problems: list[Problem] = []
        self.broken = Broken()

    def report(self, path: Path, message: str, *, at_key: bool = False) -> None:
        self.problems.append(self.doc.problem(path, message, at_key=at_key))

    def fail(self, path: Path, message: str, *, at_key: bool = False) -> None:
        """Report a value that cannot be used and mark it broken."""
        self.report(path, message, at_key=at_key)
        self.broken.mark(path)

    def missing(self, path: Path, name: str) -> None:
        """A required key is absent: name it, locate its parent mapping."""
        line, col = self.doc.where(path, at_key=True)
        self.problems.append(Problem(self.doc.source, line, col, dotted(path + (name,)),
                                     "missing required key"))
        self.broken.mark(path + (name,))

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

    def boolean(self, value, path: Path) -> bool | None:
        if not isinstance(value, bool):
            self.fail(path, f"expected true or false, got {describe(value)}")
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
                self.report(path + (k,), f"unknown key; expected one of: {hint}", at_key=True)
        return value

    def value(self, hint, value, path: Path, default=None):
        """The value read as ``hint``, or None (reported and marked) if it can't be."""
        if hint is float:
            return self.number(value, path)
        if hint is int:
            return self.integer(value, path)
        if hint is str:
            return self.text(value, path)
        if hint is bool:
            return self.boolean(value, path)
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

    def read_fields(self, cls, data, path: Path, defaults=None, *, skip=(), extra_allowed=()):
        """The keyword arguments of ``cls`` read from the mapping ``data``, or
        None if it is no mapping. A missing or broken key takes the field
        default, or the matching attribute of ``defaults`` when given; a
        required one None."""
        hints = typing.get_type_hints(cls)
        own = [f for f in fields(cls) if f.name not in skip and not f.metadata.get("internal")]
        data = self.mapping(data, path, [f.name for f in own] + list(extra_allowed))
        if data is None:
            return None
        values = {}
        for f in own:
            here = path + (f.name,)
            got = None
            if f.name in data:
                got = self.value(hints[f.name], data[f.name], here,
                                 getattr(defaults, f.name, None))
                check = f.metadata.get("check")
                checked = got is not None and check and not is_dataclass(got)
                message = check(got) if checked else None
                if message:
                    self.fail(here, f"{message}, got {describe(got)}")
                    got = None
                if got is None:
                    self.broken.mark(here)
            elif f.metadata.get("required"):
                self.missing(path, f.name)
            values[f.name] = _fallback(f, defaults) if got is None else got
        return values

    def section(self, cls, data, path: Path, defaults=None, *, skip=(), extra_allowed=()):
        """``cls`` read from the mapping ``data`` (see ``read_fields``), or None."""
        values = self.read_fields(cls, data, path, defaults, skip=skip, extra_allowed=extra_allowed)
        return None if values is None else cls(**values)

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
        if (isinstance(got, UniformDelay) and self.broken.known(path + ("low",), path + ("high",))
                and got.low > got.high):
            self.fail(path + ("high",), f"expected at least low ({got.low:g}), got {got.high:g}")
        return got

    def robots(self, value, path: Path, defaults: RobotParams) -> tuple[Robot, ...]:
        """One Robot per entry (an unreadable field None), or () if the list
        itself is broken."""
        if isinstance(value, Refused):
            self.broken.mark(path)  # too long to read; the parser said so
            return ()
        if isinstance(value, dict):
            return self.generated(value, path, defaults)
        if not isinstance(value, list):
            self.fail(path, f"expected a list of robot entries or a mapping with 'generate', "
                      f"got {describe(value)}")
            return ()
        if not value:
            self.fail(path, "expected at least one robot, got an empty list")
            return ()
        if len(value) > MAX_ROBOTS:
            self.fail(path, f"expected at most {MAX_ROBOTS} robots, got {len(value)}; refused")
            return ()
        param_keys = [f.name for f in fields(RobotParams)]
        out = []
        for i, entry in enumerate(value):
            here = path + (i,)
            robot = self.read_fields(Robot, entry, here, skip=("params",), extra_allowed=param_keys)
            if robot is None:
                out.append(Robot(None, None, None, defaults))
                continue
            params = self.section(RobotParams, {k: v for k, v in entry.items() if k in param_keys},
                                  here, defaults)
            out.append(Robot(robot["id"], robot["start"], robot["goal"], params))
        return tuple(out)

    def generated(self, value: dict, path: Path, defaults: RobotParams) -> tuple[Robot, ...]:
        layout = self.section(Layout, value, path)
        if not self.broken.known(path):
            self.broken.mark(path)
            return ()
        starts, goals = generate(layout)
        return tuple(Robot(i + 1, s, g, defaults) for i, (s, g) in enumerate(zip(starts, goals)))

    def events(self, value, path: Path) -> tuple[Event, ...]:
        """One Event per entry (an unreadable field None); Event's fields
        besides t, action and robot are read as keys of the entry."""
        if not isinstance(value, list):
            self.fail(path, f"expected a list of events, got {describe(value)}")
            return ()
        more = [f.name for f in fields(Event) if f.name not in EVENT_ENCODED]
        out = []
        for i, entry in enumerate(value):
            here = path + (i,)
            if self.mapping(entry, here, ["t", *EVENT_ACTIONS, *more]) is None:
                out.append(Event(None, None, None))
                continue
            extra = self.read_fields(Event, {k: entry[k] for k in more if k in entry}, here,
                                     skip=EVENT_ENCODED)
            t = None
            if "t" in entry:
                t = self.number(entry["t"], here + ("t",))
                if t is not None and t < 0:
                    self.fail(here + ("t",), f"expected a time >= 0, got {t:g}")
                    t = None
            else:
                self.missing(here, "t")
            actions = [a for a in EVENT_ACTIONS if a in entry]
            if len(actions) != 1:
                self.fail(here, f"expected 't' and exactly one of {', '.join(EVENT_ACTIONS)}, "
                          f"got {len(actions)} of them", at_key=True)
                out.append(Event(t, None, None, **extra))
                continue
            rid = self.robot_id(entry[actions[0]], here + (actions[0],))
            if "mode" in entry and actions[0] != "fail":
                self.fail(here + ("mode",), f"expected mode only with fail, got it with "
                          f"{actions[0]}", at_key=True)
            out.append(Event(t, actions[0], rid, **extra))
        return tuple(out)

    def scenario(self) -> Scenario | None:
        """The partial Scenario, or None if the document is no mapping."""
        values = self.read_fields(Scenario, self.doc.data, (), skip=("robots", "events"),
                                  extra_allowed=("robots", "events"))
        if values is None:
            return None
        data = self.doc.data
        values["source"] = self.doc.source
        if "robots" in data:
            values["robots"] = self.robots(data["robots"], ("robots",), values["robot_defaults"])
        else:
            self.missing((), "robots")
            values["robots"] = ()
        values["events"] = self.events(data["events"], ("events",)) if "events" in data else ()
        return Scenario(**values)


def _fallback(f, defaults):
    """The value a missing or broken field takes (None for a required one)."""
    if defaults is not None:
        return getattr(defaults, f.name)
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return None


# --- cross-field and physical checks (SPEC §2) -------------------------------


def cross_checks(scenario: Scenario, doc: Document, broken: Broken | None = None) -> list[Problem]:
    """The checks that compare keys, on a partial scenario: each one skips
    when an input it needs is in ``broken``."""
    broken = broken or Broken()
    return identity_checks(scenario, doc, broken) + physical_checks(scenario, doc, broken)


def _label(robots, i: int) -> str:
    rid = robots[i].id
    return f"robot {rid!r}" if rid is not None else f"the robot at robots[{i}]"


def _some_ids(ids: list) -> str:
    return ", ".join(repr(i) for i in ids[:8]) + (" ..." if len(ids) > 8 else "")


def identity_checks(scenario: Scenario, doc: Document, broken: Broken) -> list[Problem]:
    """Robot ids are unique and of one kind; the leader and every event name a robot."""
    problems: list[Problem] = []
    robots = scenario.robots
    readable = [i for i in range(len(robots)) if broken.known(("robots", i, "id"))]
    ids = [robots[i].id for i in readable]
    if len({type(rid) for rid in ids}) > 1:
        problems.append(doc.problem(("robots",), "expected robot ids all integers or all "
                                                 "names, got a mix"))
    seen: dict = {}
    for i in readable:
        rid = robots[i].id
        if rid in seen:
            problems.append(doc.problem(("robots", i, "id"), f"expected a unique id, got {rid!r} "
                                        f"again (first at robots[{seen[rid]}])"))
        seen.setdefault(rid, i)
    if not robots or len(readable) < len(robots):
        return problems  # an unread id might be the one named
    if broken.known(("leader",)) and scenario.leader not in seen:
        problems.append(doc.problem(("leader",), f"expected the id of a robot ({_some_ids(ids)}), "
                                                 f"got {scenario.leader!r}"))
    for i, ev in enumerate(scenario.events):
        here = ("events", i, ev.action)
        if ev.action is not None and broken.known(here) and ev.robot not in seen:
            problems.append(doc.problem(here, f"expected the id of a robot ({_some_ids(ids)}), "
                                              f"got {ev.robot!r}"))
    return problems


def _param_path(doc: Document, i: int, name: str) -> Path:
    """Where robot i's parameter came from: its own entry or robot_defaults."""
    try:
        entry = doc.data["robots"][i]
    except (KeyError, IndexError, TypeError):
        entry = None
    overridden = isinstance(entry, dict) and name in entry
    return ("robots", i, name) if overridden else ("robot_defaults", name)


def physical_checks(scenario: Scenario, doc: Document,
                    broken: Broken | None = None) -> list[Problem]:
    """Periods, delays and event times against each other; radio ranges
    against radius sums; starts and goals apart."""
    broken = broken or Broken()
    known = broken.known
    problems: list[Problem] = []
    t = scenario.time
    if known(("time", "Tc"), ("time", "Tp")) and t.Tc > t.Tp:
        problems.append(doc.problem(("time", "Tc"),
                                    f"expected at most Tp ({t.Tp:g}), got {t.Tc:g}"))
    pl = scenario.planner
    if known(("planner", "compute_time"), ("time", "Tc")) and pl.compute_time >= t.Tc:
        problems.append(doc.problem(("planner", "compute_time"),
                                    f"expected less than Tc ({t.Tc:g}), got {pl.compute_time:g}"))
    if (known(("planner", "plan_copies"), ("planner", "copy_gap"), ("planner", "wait_fraction"),
              ("time", "Tc"))
            and (pl.plan_copies - 1) * pl.copy_gap >= pl.wait_fraction * t.Tc):
        problems.append(doc.problem(("planner", "copy_gap"),
                                    f"expected the last copy of a PLAN within the wait "
                                    f"(plan_copies - 1) * copy_gap < wait_fraction * Tc "
                                    f"({pl.wait_fraction * t.Tc:g} s), got {pl.copy_gap:g}"))
    r = scenario.routing
    if known(("routing", "election"), ("routing", "timeout")) and r.election <= r.timeout:
        problems.append(doc.problem(("routing", "election"),
                                    f"expected more than routing.timeout ({r.timeout:g}), "
                                    f"got {r.election:g}"))
    if known(("time", "t_max")):
        for i, ev in enumerate(scenario.events):
            if known(("events", i, "t")) and ev.t is not None and ev.t > t.t_max:
                problems.append(doc.problem(("events", i, "t"), f"expected a time within t_max "
                                                                f"({t.t_max:g}), got {ev.t:g}"))
    robots = scenario.robots

    def param_known(i: int, name: str) -> bool:
        return broken.readable(("robots", i)) and known(_param_path(doc, i, name))

    sized = np.array([i for i in range(len(robots)) if param_known(i, "radius")], dtype=int)
    if len(sized) > 1:
        problems.extend(_range_checks(robots, doc, sized, param_known))
        for what in ("start", "goal"):
            placed = np.array([i for i in sized if known(("robots", int(i), what))], dtype=int)
            if len(placed) > 1:
                problems.extend(_overlaps(robots, doc, what, placed))
    return problems


def _range_checks(robots, doc: Document, sized: np.ndarray, param_known) -> list[Problem]:
    """Rbar_n must exceed R_n + R_j for every other j (among the robots whose
    radius is known): compare with the largest other radius (the largest
    overall, or the second largest for the robot that holds it)."""
    radius = np.array([robots[i].params.radius for i in sized])
    order = np.argsort(radius)
    other_max = np.full(len(sized), radius[order[-1]])
    other_max[order[-1]] = radius[order[-2]]
    problems, reported = [], set()
    for k, i in enumerate(sized.tolist()):
        rbar = robots[i].params.comm_range
        if rbar > radius[k] + other_max[k] or not param_known(i, "comm_range"):
            continue
        path = _param_path(doc, i, "comm_range")
        if path in reported:
            continue
        reported.add(path)
        problems.append(doc.problem(path, f"expected more than the radius sum "
                                          f"{radius[k] + other_max[k]:g} ({_label(robots, i)} "
                                          f"and its largest neighbour), got {rbar:g}"))
    return problems


def _overlaps(robots, doc: Document, what: str, placed: np.ndarray) -> list[Problem]:
    """Pairs among the robots ``placed`` (indices, ascending) whose discs
    overlap at their ``what``."""
    pts = np.array([getattr(robots[i], what) for i in placed])
    radius = np.array([robots[i].params.radius for i in placed])
    pairs = cKDTree(pts).query_pairs(2 * radius.max(), output_type="ndarray")
    if len(pairs) == 0:
        return []
    p, q = pairs[:, 0], pairs[:, 1]
    dist = np.hypot(*(pts[p] - pts[q]).T)
    need = radius[p] + radius[q]
    bad = np.flatnonzero(dist < need)
    bad = bad[np.lexsort((placed[p[bad]], placed[q[bad]]))]
    out = []
    for k in bad[:MAX_LISTED]:
        a, b = sorted((int(placed[p[k]]), int(placed[q[k]])))
        rid = robots[a].id
        named = f" (id {rid!r})" if rid is not None else ""
        out.append(doc.problem(("robots", b, what), f"expected at least {need[k]:g} m from "
                                                    f"robots[{a}]{named}, got {dist[k]:.4g} m"))
    if len(bad) > MAX_LISTED:
        out.append(doc.problem(("robots",), f"{len(bad) - MAX_LISTED} more overlapping {what}s"))
    return out
