"""The scenario format as Markdown, rendered from the model's metadata.

One table per mapping (key, type, default, allowed values, meaning), in the
order of the model: the top level, then each section, the tagged ``model``
unions with each model's keys, the robot entries, the generated layouts and
the events. ``docs/make_scenario_reference.py`` writes it to
``docs/scenario.md``.
"""

from __future__ import annotations

import inspect
import re
import typing
from dataclasses import MISSING, is_dataclass

from . import layouts
from .model import EVENT_ACTIONS, Event, Robot, RobotId, Scenario, Vec2
from .schema import (
    EVENT_TIME,
    check_keywords,
    default_of,
    event_keys,
    flattened,
    is_required,
    keys,
    listed,
    section_doc,
    tagged,
)

COMMAND = "python docs/make_scenario_reference.py"
HEADER = (f"<!-- Generated from manet_sim/scenario/model.py by `{COMMAND}`; "
          "do not edit by hand. -->")

INTRO = """\
A scenario is one YAML mapping; `scenarios/paper-4-robots.yaml` shows the
shape. Each table below lists the keys of one mapping: its type, its default
(*required* when it has none), the values it accepts and its meaning, unit
first. Unknown keys, wrong types, NaN or infinite numbers and duplicate keys
are errors, and so are the cross-field checks that the meanings name (such as
`time.Tc` at most `time.Tp`); `manet-sim validate FILE` reports all of them
in one run. `manet-sim schema` prints the same format as a JSON Schema."""

COLUMNS = "| key | type | default | allowed | meaning |\n|---|---|---|---|---|"


def markdown() -> str:
    """The whole scenario format reference, as Markdown."""
    parts = [HEADER, "", "# Scenario format", "", INTRO]
    parts += _mapping_sections(Scenario, "", "Top level")
    return re.sub(r"\n{3,}", "\n\n", "\n".join(parts)).rstrip() + "\n"


def _mapping_sections(cls, path: str, title: str, intro: str = "") -> list[str]:
    """The table of ``cls`` under ``title``, then the sections of its children."""
    hints = typing.get_type_hints(cls)
    rows, children = [], []
    for f in keys(cls):
        hint = hints[f.name]
        rows.append(_row(f, hint))
        here = f"{path}.{f.name}" if path else f.name
        if tagged(hint):
            children += _union_sections(hint, here, f.metadata.get("doc") or "")
        elif listed(hint) is Robot:
            children += _robot_sections(here, f.metadata.get("doc") or "")
        elif listed(hint) is Event:
            children += _event_section(here)
        elif is_dataclass(hint):
            children += _mapping_sections(hint, here, f"`{here}`", section_doc(hint))
    return [""] + _heading(2, title, intro) + [COLUMNS] + rows + children


def _union_sections(hint, path: str, doc: str) -> list[str]:
    """A tagged union: what picks the model, then a table per model."""
    names = ", ".join(f"`{m.model}`" for m in tagged(hint))
    out = [""] + _heading(2, f"`{path}`", f"{_sentence(doc)} The key `model` (required) picks "
                                         f"one of {names}; the other keys depend on it.")
    for model in tagged(hint):
        out += [""] + _heading(3, f"`{path}` with `model: {model.model}`", section_doc(model))
        rows = _rows(model)
        out += [COLUMNS, *rows] if rows else ["No further keys."]
    return out


def _robot_sections(path: str, doc: str) -> list[str]:
    """The two forms of ``robots``: a list of entries, a generated layout."""
    hints = typing.get_type_hints(Robot)
    inner = flattened(Robot)
    names = {f.name for f in inner}
    rows = [_row(f, hints[f.name]) for f in keys(Robot) if f.name not in names]
    holders = []
    for f in inner:
        cls = hints[f.name]
        holders.append(f"`{_holder(cls)}`")
        rows += [_row(g, hint, default=f"from `{_holder(cls)}.{g.name}`")
                 for g, hint in zip(keys(cls), _hints(cls))]
    intro = (f"{_sentence(doc)} Each entry is a mapping; it may set any "
             f"{' or '.join(holders)} key for this robot only.")
    out = [""] + _heading(2, f"`{path}`: a list of robot entries", intro) + [COLUMNS] + rows
    families = inspect.cleandoc(layouts.__doc__ or "").split("\n", 1)[1:]
    intro = (f"Instead of a list, `{path}` may be a mapping `{{generate: FAMILY, count: N, ...}}` "
             f"that generates the team. " + "".join(families).strip())
    out += [""] + _heading(2, f"`{path}`: a generated layout", intro)
    return out + [COLUMNS, *_rows(layouts.Layout)]


def _hints(cls) -> list:
    hints = typing.get_type_hints(cls)
    return [hints[f.name] for f in keys(cls)]


def _holder(cls) -> str:
    """The top-level key that holds a section of type ``cls``."""
    hints = typing.get_type_hints(Scenario)
    return next(f.name for f in keys(Scenario) if hints[f.name] is cls)


def _event_section(path: str) -> list[str]:
    """Events: ``t``, one action naming a robot, and any key() field of Event."""
    hints = typing.get_type_hints(Event)
    actions = ", ".join(f"`{a}`" for a in EVENT_ACTIONS)
    rows = [f"| `t` | number | *required* | >= 0 | {EVENT_TIME['description']} |"]
    rows += [f"| `{a}` | {_type(RobotId)} | | the id of a robot | the robot it applies to |"
             for a in EVENT_ACTIONS]
    rows += [_row(f, hints[f.name]) for f in event_keys()]
    intro = (f"A list of mappings, each with `t` and exactly one of {actions}. "
             f"{_sentence(section_doc(Event))}")
    return [""] + _heading(2, f"`{path}`", intro) + [COLUMNS] + rows


def _rows(cls) -> list[str]:
    return [_row(f, hint) for f, hint in zip(keys(cls), _hints(cls))]


def _row(f, hint, default: str | None = None) -> str:
    if default is None:
        value = default_of(f)
        default = ("*required*" if is_required(f)
                   else "see meaning" if f.default is None
                   else "" if value is MISSING else f"`{_yaml(value)}`")
    doc = f.metadata.get("doc") or ("see below" if is_dataclass(hint) else "")
    cells = [f"`{f.name}`", _type(hint), default, _allowed(f, hint), doc]
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _type(hint) -> str:
    if hint is float:
        return "number"
    if hint is int:
        return "integer"
    if hint is str:
        return "text"
    if hint is bool:
        return "true or false"
    if hint == RobotId:
        return "robot id (integer or text)"
    if hint == Vec2:
        return "[x, y]"
    if tagged(hint):
        return "mapping with `model`"
    if is_dataclass(hint):
        return "mapping"
    entry = listed(hint)
    if entry is Robot:
        return "list of entries, or a mapping"
    if entry is Event:
        return "list of events"
    raise TypeError(f"no type name for {hint!r}")


def _allowed(f, hint) -> str:
    if tagged(hint):
        return "`model`: " + ", ".join(f"`{m.model}`" for m in tagged(hint))
    kw = check_keywords(f.metadata.get("check"))
    if "enum" in kw:
        return ", ".join(f"`{v}`" for v in kw["enum"])
    low = (f"({kw['exclusiveMinimum']:g}" if "exclusiveMinimum" in kw
           else f"[{kw['minimum']:g}" if "minimum" in kw else None)
    high = (f"{kw['exclusiveMaximum']:g})" if "exclusiveMaximum" in kw
            else f"{kw['maximum']:g}]" if "maximum" in kw else None)
    if low and high:
        return f"{low}, {high}"
    if low:
        return ("> " if low[0] == "(" else ">= ") + low[1:]
    if high:
        return ("< " if high[-1] == ")" else "<= ") + high[:-1]
    return ""


def _yaml(value) -> str:
    """A default written as in a scenario file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, str):
        return value if value else '""'
    if isinstance(value, list):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_yaml(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _heading(level: int, title: str, intro: str) -> list[str]:
    intro = intro.replace("``", "`")
    out = ["#" * level + " " + title, ""]
    return out + [intro, ""] if intro else out


def _sentence(text: str) -> str:
    text = text.strip()
    if not text:
        return ""
    text = text[0].upper() + text[1:]
    return text if text.endswith(".") else text + "."
