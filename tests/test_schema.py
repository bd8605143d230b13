"""`manet-sim schema`: a valid JSON Schema (draft 2020-12) of the scenario
format that every shipped scenario meets and broken documents do not."""

import copy
import json
import subprocess
import sys
import typing
from dataclasses import fields, is_dataclass
from pathlib import Path

import pytest
import yaml
from jsonschema import Draft202012Validator as Validator

from manet_sim.scenario.layouts import Layout
from manet_sim.scenario.model import ALGORITHMS, Scenario
from manet_sim.scenario.schema import json_schema

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"

SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted(
    (ROOT / "tests" / "golden").glob("*.yaml"))
PAPER = yaml.safe_load(PAPER_4.read_text())


def test_the_schema_is_a_valid_draft_2020_12_schema():
    schema = json_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    Validator.check_schema(schema)


def test_the_schema_carries_docs_defaults_and_enums_from_the_model():
    top = json_schema()["properties"]
    assert top["algorithm"]["enum"] == list(ALGORITHMS)
    assert top["algorithm"]["default"] == "adaptive"
    assert top["time"]["properties"]["Tp"] == {
        "description": "s; planning horizon", "type": "number", "exclusiveMinimum": 0,
        "default": 2.0}
    assert top["radio"]["properties"]["loss"]["maximum"] == 1
    assert json_schema()["required"] == ["name", "robots", "leader"]


def properties(node):
    """Every (name, schema) under a "properties" anywhere in ``node``."""
    if isinstance(node, dict):
        for name, sub in node.get("properties", {}).items():
            yield name, sub
        for sub in node.values():
            yield from properties(sub)
    elif isinstance(node, list):
        for sub in node:
            yield from properties(sub)


def documented_keys(cls, seen=None) -> set:
    """Names of the fields given a doc by key(), in ``cls`` and every dataclass it holds."""
    seen = set() if seen is None else seen
    if cls in seen:
        return set()
    seen.add(cls)
    names = {f.name for f in fields(cls) if f.metadata.get("doc")}
    for hint in typing.get_type_hints(cls).values():
        for inner in (hint, *typing.get_args(hint)):
            if is_dataclass(inner):
                names |= documented_keys(inner, seen)
    return names


def test_every_documented_key_carries_its_doc_as_description():
    documented = documented_keys(Scenario) | documented_keys(Layout)
    assert {"Tp", "loss", "generate", "value", "max"} <= documented
    undocumented = {name for name, sub in properties(json_schema())
                    if name in documented and "description" not in sub}
    assert not undocumented


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_scenario_meets_the_schema(path):
    doc = yaml.safe_load(path.read_text())
    errors = [e.message for e in Validator(json_schema()).iter_errors(doc)]
    assert not errors, errors


def broken(edit):
    doc = copy.deepcopy(PAPER)
    edit(doc)
    return doc


BROKEN = {
    "unknown top key": broken(lambda d: d.update(colour="red")),
    "unknown nested key": broken(lambda d: d["time"].update(Tx=1.0)),
    "unknown robot key": broken(lambda d: d["robots"][0].update(speed=2.0)),
    "text for a number": broken(lambda d: d["time"].update(Tp="soon")),
    "unknown delay model": broken(lambda d: d["radio"].update(delay={"model": "gaussian"})),
    "delay key of another model": broken(lambda d: d["radio"].update(
        delay={"model": "constant", "low": 0.1})),
    "uniform delay without high": broken(lambda d: d["radio"].update(
        delay={"model": "uniform", "low": 0.1})),
    "three numbers for a point": broken(lambda d: d["robots"][1].update(start=[0, 1, 2])),
    "negative radius": broken(lambda d: d["robot_defaults"].update(radius=-0.1)),
    "loss above one": broken(lambda d: d["radio"].update(loss=1.5)),
    "unknown algorithm": broken(lambda d: d.update(algorithm="best")),
    "missing leader": broken(lambda d: d.pop("leader")),
    "empty robot list": broken(lambda d: d.update(robots=[])),
    "unknown layout family": broken(lambda d: d.update(robots={"generate": "spiral", "count": 4})),
    "event with two actions": broken(lambda d: d.update(
        events=[{"t": 1.0, "fail": 1, "recover": 1}])),
    "robot id a list": broken(lambda d: d["robots"][0].update(id=[1])),
}


@pytest.mark.parametrize("doc", BROKEN.values(), ids=BROKEN.keys())
def test_a_broken_document_does_not_meet_the_schema(doc):
    assert not Validator(json_schema()).is_valid(doc)


def test_generated_layouts_and_events_meet_the_schema():
    doc = broken(lambda d: d.update(robots={"generate": "circle-swap", "count": 6},
                                    events=[{"t": 1.0, "fail": 2}, {"t": 2.0, "recover": 2}],
                                    radio={"delay": {"model": "uniform", "low": 0.001,
                                                     "high": 0.01},
                                           "jitter": {"model": "none"}}))
    assert Validator(json_schema()).is_valid(doc)


def test_cli_schema_prints_the_schema_as_json():
    proc = subprocess.run([sys.executable, "-m", "manet_sim", "schema"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == json_schema()
