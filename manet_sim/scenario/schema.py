"""The scenario format as a JSON Schema (draft 2020-12), built from the model.

Everything comes from ``model.py``: each dataclass field is a key (its
``key(...)`` doc, default and required flag), nested dataclasses are
mappings, unions of dataclasses with a ``model`` tag are discriminated
``oneOf``s, and a check's ``json_schema`` attribute gives its bounds. The
schema describes the shape of one file; the cross-field checks (Tc <= Tp,
radius sums, overlaps, known robot ids) are the loader's.
"""

from __future__ import annotations

import copy
import typing
from dataclasses import MISSING, fields, is_dataclass

from . import layouts
from .load import EVENT_ENCODED
from .model import EVENT_ACTIONS, MAX_ROBOTS, Event, Robot, RobotId, Scenario, Vec2

DIALECT = "https://json-schema.org/draft/2020-12/schema"

# Checks defined outside model.py without a json_schema attribute.
_OUTSIDE_MODEL = {
    layouts._family: {"enum": list(layouts.FAMILIES)},
    layouts._team_size: {"minimum": 1, "maximum": MAX_ROBOTS},
}
EVENT_TIME = {"description": "s; when it happens, within time.t_max", "type": "number",
              "minimum": 0}  # Event.t is written by the loader's own rule


def json_schema() -> dict:
    """The JSON Schema of a scenario file."""
    schema = {"$schema": DIALECT, "title": "manet-sim scenario",
              "description": "One scenario file of manet-sim (YAML read as JSON data)."}
    schema.update(_mapping(Scenario))
    schema["$defs"] = {
        "robot_id": {"description": "integer or non-empty text",
                     "anyOf": [{"type": "integer"}, {"type": "string", "minLength": 1}]},
        "vec2": {"description": "[x, y] in m", "type": "array", "items": {"type": "number"},
                 "minItems": 2, "maxItems": 2},
    }
    return schema


# --- what the model says about one key, shared with scenario.reference -------


def keys(cls) -> list:
    """The fields of ``cls`` that are keys of a file (not internal ones)."""
    return [f for f in fields(cls) if not f.metadata.get("internal")]


def check_keywords(check) -> dict:
    """The JSON-Schema keywords that a value check guarantees ({} if unknown)."""
    if check is None:
        return {}
    return copy.deepcopy(getattr(check, "json_schema", None) or _OUTSIDE_MODEL.get(check, {}))


def is_required(f) -> bool:
    return bool(f.metadata.get("required"))


def default_of(f):
    """The field's default as plain data, or MISSING: required, a section,
    or None (a default that another key decides, as its doc says)."""
    if is_required(f) or f.default is MISSING or f.default is None:
        return MISSING
    return plain(f.default)


def event_keys() -> list:
    """Event's fields written as keys of an entry (besides the action)."""
    return [f for f in keys(Event) if f.name not in EVENT_ENCODED]


def plain(value):
    """A default as JSON data: tuples as lists, a tagged dataclass as a mapping."""
    if is_dataclass(value):
        tag = {"model": value.model} if hasattr(value, "model") else {}
        return {**tag, **{f.name: plain(getattr(value, f.name)) for f in keys(type(value))}}
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    return value


def tagged(hint) -> tuple | None:
    """The dataclasses of a union picked by their ``model`` tag, else None."""
    if typing.get_origin(hint) is typing.Union:
        args = typing.get_args(hint)
        if all(is_dataclass(a) and isinstance(getattr(a, "model", None), str) for a in args):
            return args
    return None


def listed(hint):
    """The entry class of a ``tuple[X, ...]`` key, else None."""
    if typing.get_origin(hint) is tuple:
        return typing.get_args(hint)[0]
    return None


def flattened(cls) -> list:
    """The dataclass-typed fields of an entry whose keys sit in the entry
    itself (a robot entry's RobotParams)."""
    hints = typing.get_type_hints(cls)
    return [f for f in keys(cls) if is_dataclass(hints[f.name])]


# --- schema pieces -------------------------------------------------------


def _mapping(cls, tag: str | None = None, extra: dict | None = None) -> dict:
    hints = typing.get_type_hints(cls)
    props: dict = {}
    required: list[str] = []
    if tag is not None:
        props["model"] = {"const": tag}
        required.append("model")
    for f in keys(cls):
        props[f.name] = _key(f, hints[f.name])
        if is_required(f):
            required.append(f.name)
    props.update(extra or {})
    out = {"type": "object", "properties": props, "additionalProperties": False}
    if required:
        out["required"] = required
    doc = section_doc(cls)
    if doc:
        out["description"] = doc
    return out


def section_doc(cls) -> str:
    """The class docstring, unless it is the one dataclass() makes up."""
    doc = " ".join((cls.__doc__ or "").split())
    return "" if doc.startswith(cls.__name__ + "(") else doc


def _key(f, hint) -> dict:
    out = _value(hint)
    doc = f.metadata.get("doc")
    if not doc and is_dataclass(hint):
        doc = section_doc(hint) or "mapping of " + ", ".join(out["properties"])
    if doc:
        out = {"description": doc, **out}
    out.update(check_keywords(f.metadata.get("check")))
    default = default_of(f)
    if default is not MISSING:
        out["default"] = default
    return out


def _value(hint) -> dict:
    if hint is float:
        return {"type": "number"}
    if hint is int:
        return {"type": "integer"}
    if hint is str:
        return {"type": "string"}
    if hint is bool:
        return {"type": "boolean"}
    if hint == RobotId:
        return {"$ref": "#/$defs/robot_id"}
    if hint == Vec2:
        return {"$ref": "#/$defs/vec2"}
    models = tagged(hint)
    if models:
        return {"oneOf": [_mapping(m, tag=m.model) for m in models]}
    if is_dataclass(hint):
        return _mapping(hint)
    entry = listed(hint)
    if entry is Robot:
        return {"oneOf": [
            {"type": "array", "items": _robot_entry(), "minItems": 1, "maxItems": MAX_ROBOTS},
            _mapping(layouts.Layout),
        ]}
    if entry is Event:
        return {"type": "array", "items": _event()}
    raise TypeError(f"no schema for {hint!r}")


def _robot_entry() -> dict:
    """A robot entry: Robot's keys and, flattened in, every RobotParams key."""
    hints = typing.get_type_hints(Robot)
    inner = {f.name for f in flattened(Robot)}
    own = {f.name: _key(f, hints[f.name]) for f in keys(Robot) if f.name not in inner}
    params: dict = {}
    for f in flattened(Robot):
        for name, prop in _mapping(hints[f.name])["properties"].items():
            prop.pop("default", None)  # an entry's default is robot_defaults'
            params[name] = prop
    return {"type": "object", "properties": {**own, **params}, "additionalProperties": False,
            "required": [f.name for f in keys(Robot) if is_required(f)]}


def _event() -> dict:
    """An event: ``t``, exactly one action naming a robot, and Event's other keys."""
    hints = typing.get_type_hints(Event)
    props = {"t": dict(EVENT_TIME)}
    for action in EVENT_ACTIONS:
        props[action] = {"description": f"{action}: the id of the robot",
                         "$ref": "#/$defs/robot_id"}
    props.update({f.name: _key(f, hints[f.name]) for f in event_keys()})
    return {"type": "object", "description": section_doc(Event), "properties": props,
            "additionalProperties": False, "required": ["t"],
            "oneOf": [{"required": [a]} for a in EVENT_ACTIONS]}
