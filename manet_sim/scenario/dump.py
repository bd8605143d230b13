"""A Scenario back to plain data and YAML, every default written out.

``load_scenario(to_data(s)) == s``: the dict has the shape the loader reads
(robots one by one with all their parameters, models as ``{model: NAME,
...}``, events as ``{t, ACTION: id}``), so the ``scenario.yaml`` of a run
folder repeats the run. The keys come from the dataclass fields, so a key
added to the model is written without a change here.
"""

from __future__ import annotations

import enum
from dataclasses import fields, is_dataclass

import yaml

from .model import Event, Robot, Scenario
from .yaml_source import _Loader

LAST = ("robots", "events")  # the long lists go after the short settings


def to_data(scenario: Scenario) -> dict:
    """The scenario as a plain dict of every key, as the loader reads it."""
    names = [f.name for f in _own_fields(scenario)]
    order = [n for n in names if n not in LAST] + [n for n in LAST if n in names]
    return {n: _plain(getattr(scenario, n)) for n in order}


def to_yaml(scenario: Scenario) -> str:
    """``to_data`` as YAML text that reads back to the identical scenario."""
    data = to_data(scenario)
    for k in LAST:
        if k in data:
            data[k] = [_Flow(entry) for entry in data[k]]
    header = "# The resolved scenario, every default filled in: running it repeats the run.\n"
    return header + yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True,
                              default_flow_style=False, width=4096)


def _own_fields(obj) -> list:
    return [f for f in fields(obj) if not f.metadata.get("internal")]


def _plain(value):
    if isinstance(value, Robot):
        return _robot(value)
    if isinstance(value, Event):
        return _event(value)
    if is_dataclass(value):
        out = {}
        model = getattr(type(value), "model", None)
        if isinstance(model, str):  # a modelled section: the class attribute names it
            out["model"] = model
        out.update((f.name, _plain(getattr(value, f.name))) for f in _own_fields(value))
        return out
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, enum.Enum):
        return _plain(value.value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"no plain form for {type(value).__name__}")


def _robot(robot: Robot) -> dict:
    """A robot entry: its own keys, then its parameters at the same level (the
    loader reads a robot's parameters from the entry itself)."""
    out, params = {}, {}
    for f in _own_fields(robot):
        value = getattr(robot, f.name)
        if is_dataclass(value):
            params.update(_plain(value))
        else:
            out[f.name] = _plain(value)
    return {**out, **params}


def _event(event: Event) -> dict:
    """``{t, ACTION: robot id, ...any further keys}``."""
    out = {"t": _plain(event.t), event.action: _plain(event.robot)}
    out.update((f.name, _plain(getattr(event, f.name))) for f in _own_fields(event)
               if f.name not in ("t", "action", "robot")
               and (f.name != "mode" or event.action == "fail"))
    return out


class _Flow(dict):
    """A mapping written on one line: one robot or event per line."""


class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):  # type: ignore[misc]
    """Safe dumper that quotes every string our loader would read as something
    else: it resolves plain scalars exactly as the loader does (the loader
    also reads YAML 1.2 floats such as ``1e-3``). Floats are written with
    repr, which reads back to the identical float."""


_Dumper.yaml_implicit_resolvers = {k: list(v) for k, v in _Loader.yaml_implicit_resolvers.items()}
_Dumper.add_representer(
    _Flow, lambda dumper, data: dumper.represent_mapping("tag:yaml.org,2002:map", data,
                                                         flow_style=True))
