"""The shape of the package: the core is pure, every scenario key is documented."""

import subprocess
import sys
import typing
from dataclasses import fields, is_dataclass

from conftest import ROOT

from manet_sim.scenario.model import DELAY_MODELS, Robot, Scenario


def test_core_and_metrics_import_without_simpy_yaml_or_matplotlib():
    code = ("import sys\n"
            "for m in ('simpy', 'yaml', 'matplotlib'): sys.modules[m] = None\n"
            "import manet_sim.core.motion, manet_sim.core.trajectory, manet_sim.core.messages\n"
            "import manet_sim.core.geometry, manet_sim.core.streams, manet_sim.metrics\n"
            "import manet_sim.core.routing, manet_sim.core.ordering, manet_sim.core.planner\n"
            "import manet_sim.core.bspline, manet_sim.checks\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr


def scenario_keys(cls, prefix=""):
    hints = typing.get_type_hints(cls)
    for f in fields(cls):
        if f.metadata.get("internal"):
            continue
        if f.name == "params":
            continue  # a robot entry's overrides are the robot_defaults keys
        elif f.name == "robots":
            yield "robots"
            yield from scenario_keys(Robot, "robots[].")
        elif f.name == "delay":
            yield prefix + "delay.model"
            for model in DELAY_MODELS.values():
                yield from scenario_keys(model, prefix + "delay.")
        elif is_dataclass(hints[f.name]):
            yield from scenario_keys(hints[f.name], prefix + f.name + ".")
        else:
            yield prefix + f.name


def test_readme_documents_every_scenario_key():
    readme = (ROOT / "README.md").read_text()
    missing = [k for k in scenario_keys(Scenario) if f"`{k}`" not in readme]
    assert not missing, f"README lacks: {missing}"
