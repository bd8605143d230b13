"""docs/scenario.md is the generated reference of the scenario format: it is
up to date with the model and names every key of every section."""

import typing
from dataclasses import fields, is_dataclass
from pathlib import Path


from manet_sim.scenario import layouts
from manet_sim.scenario.model import EVENT_ACTIONS, Event, Scenario
from manet_sim.scenario.reference import COMMAND, markdown

ROOT = Path(__file__).resolve().parents[1]

PAGE = ROOT / "docs" / "scenario.md"


def test_scenario_md_is_the_generated_reference():
    assert PAGE.is_file(), f"docs/scenario.md is missing; run `{COMMAND}`"
    assert PAGE.read_text(encoding="utf-8") == markdown(), (
        f"docs/scenario.md is stale; regenerate it with `{COMMAND}`")
    assert COMMAND in markdown().splitlines()[0]


def dataclasses_of(hint):
    """Every dataclass a type hint names, through unions and tuples."""
    if is_dataclass(hint):
        yield hint
    for arg in typing.get_args(hint):
        yield from dataclasses_of(arg)


def model_classes():
    seen, todo = [], [Scenario, layouts.Layout]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for hint in typing.get_type_hints(cls).values():
            todo.extend(dataclasses_of(hint))
    return seen


def test_every_key_of_every_dataclass_is_in_the_reference():
    text = markdown()
    names = {f.name for cls in model_classes() for f in fields(cls)
             if not f.metadata.get("internal")}
    # a robot entry's parameters sit in the entry; an event names its action
    names -= {"params", "action", "robot"}
    names |= set(EVENT_ACTIONS) | {"model"}
    missing = sorted(n for n in names if f"`{n}`" not in text)
    assert not missing, f"the reference lacks: {missing}"
    assert {Event, layouts.Layout} <= set(model_classes())
