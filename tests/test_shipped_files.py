"""Every scenario and sweep file shipped in scenarios/ loads and checks clean."""

from pathlib import Path

import pytest

from manet_sim import load_scenario
from manet_sim.scenario.sweep_file import load_sweep

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenario_loads(path):
    scenario = load_scenario(path)
    assert scenario.name and len(scenario.robots) >= 1


@pytest.mark.parametrize("path", sorted((SCENARIOS / "sweeps").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_sweep_loads_and_every_run_has_its_own_id(path):
    sweep = load_sweep(str(path))
    ids = [r.run_id + str(r.replicate) for r in sweep.runs]
    assert sweep.runs and len(set(ids)) == len(ids)
