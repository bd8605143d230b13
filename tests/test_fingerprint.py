"""Fingerprints: the same scenario and seed give the same message log, in
this process, in another process, and as pinned in tests/golden/.

Only runs whose arithmetic is exact are pinned bit for bit here (`direct`
motion over a faulty radio, routing through a leader failure). Planner runs
differ in the last bits between BLAS kernels; tests/test_golden.py checks
them within a tolerance.

When a change is meant to alter what runs do, update the pins with
``MANET_SIM_UPDATE_GOLDEN=1 pytest tests/test_fingerprint.py`` and say in
the commit why the runs changed.
"""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from manet_sim import load_scenario, simulate

ROOT = Path(__file__).resolve().parents[1]

GOLDEN = ROOT / "tests" / "golden"
PINS = GOLDEN / "fingerprints.json"
SCENARIOS = ["leader-failure", "radio-faults"]  # exact arithmetic only


def test_every_golden_scenario_is_checked():
    assert sorted(p.stem for p in GOLDEN.glob("*.yaml")) == ["leader-failure", "planner-pair",
                                                              "radio-faults"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_golden_fingerprint(name):
    got = simulate(load_scenario(GOLDEN / f"{name}.yaml")).summary["fingerprint"]
    pins = json.loads(PINS.read_text()) if PINS.exists() else {}
    if os.environ.get("MANET_SIM_UPDATE_GOLDEN"):
        pins[name] = got
        PINS.write_text(json.dumps(dict(sorted(pins.items())), indent=2) + "\n")
        pytest.skip("pin updated")
    assert got == pins.get(name), (
        f"{name}: the run changed (fingerprint {got}); if that is intended, rerun with "
        "MANET_SIM_UPDATE_GOLDEN=1")


def test_fingerprint_is_the_same_in_other_processes_and_hash_seeds():
    path = GOLDEN / "radio-faults.yaml"
    here = simulate(load_scenario(path)).summary["fingerprint"]
    for hash_seed in ("0", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        proc = subprocess.run([sys.executable, "-c",
                               "import manet_sim, json; s = manet_sim.load_scenario("
                               f"{str(path)!r}); print(manet_sim.simulate(s).summary"
                               "['fingerprint'])"], capture_output=True, text=True, env=env,
                              cwd=ROOT, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip() == here


def test_fingerprint_changes_with_the_seed_and_with_a_fault():
    scenario = load_scenario(GOLDEN / "radio-faults.yaml")
    base = simulate(scenario).summary["fingerprint"]
    assert simulate(dataclasses.replace(scenario, seed=12)).summary["fingerprint"] != base
    quiet = dataclasses.replace(scenario, radio=dataclasses.replace(scenario.radio, loss=0.0))
    assert simulate(quiet).summary["fingerprint"] != base
