"""Golden planner runs, checked in a way no BLAS kernel can break.

The planner's floating-point results depend on the OpenBLAS kernel numpy and
scipy pick for the CPU (Haswell, SkylakeX, Sandybridge, ...), so a planner
run's ``fingerprint`` (which hashes every plan's coefficients) is pinned
nowhere. What is pinned instead:

* the event stream (``event_fingerprint``: send and delivery times,
  receivers, losses), bit for bit: it comes from clocks, delays and seeded
  draws, whose arithmetic is exact;
* the outcome (feasible, collisions, each round's status), exactly;
* the sampled positions, within ``TOLERANCE``. Measured on planner-pair,
  the largest difference between the Haswell, Sandybridge and SkylakeX
  kernels is 3.3e-10 m; 1e-6 m is 3000 times that, and still far below
  what any change to the planner's cost, constraints or solver moves a
  path (millimetres and more).

Update with ``MANET_SIM_UPDATE_GOLDEN=1 pytest tests/test_golden.py`` when
a change is meant to alter the runs, and say in the commit why.
"""

import json
import os
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from manet_sim import load_scenario, simulate
from manet_sim.metrics import event_fingerprint

ROOT = Path(__file__).resolve().parents[1]

GOLDEN = ROOT / "tests" / "golden"
PLANNER_SCENARIOS = ["planner-pair"]
TOLERANCE = 1e-6  # m; see the module docstring


def _record(result) -> dict:
    s, trace = result.summary, result.trace
    return {
        "events": event_fingerprint(trace),
        "feasible": s["feasible"],
        "collisions": s["collisions"],
        "statuses": dict(sorted(Counter(r[4] for r in trace.rounds.rows).items())),
        "t": trace.t.tolist(),
        "pos": trace.pos.tolist(),
    }


@pytest.mark.parametrize("name", PLANNER_SCENARIOS)
def test_golden_planner_run(name):
    got = _record(simulate(load_scenario(GOLDEN / f"{name}.yaml")))
    path = GOLDEN / f"{name}.trace.json"
    if os.environ.get("MANET_SIM_UPDATE_GOLDEN"):
        path.write_text(json.dumps(got) + "\n")
        pytest.skip("golden trace updated")
    want = json.loads(path.read_text())
    for k in ("events", "feasible", "collisions", "statuses", "t"):
        assert got[k] == want[k], f"{name}: {k} changed; rerun with MANET_SIM_UPDATE_GOLDEN=1 if intended"
    drift = float(np.abs(np.array(got["pos"]) - np.array(want["pos"])).max())
    assert drift <= TOLERANCE, f"{name}: positions moved by up to {drift:.3g} m"


def test_the_tolerance_would_catch_a_changed_planner():
    """A small change to the planner's cost moves the golden paths by far
    more than the tolerance, so the check above is not vacuous."""
    import dataclasses
    scenario = load_scenario(GOLDEN / "planner-pair.yaml")
    base = simulate(scenario).trace.pos
    changed = dataclasses.replace(scenario, planner=dataclasses.replace(scenario.planner, knots=5))
    other = simulate(changed).trace.pos
    k = min(len(base), len(other))
    assert float(np.abs(base[:k] - other[:k]).max()) > 1000 * TOLERANCE


KERNELS = ("Haswell", "Sandybridge", "SkylakeX")
RUN = ("import manet_sim, sys; s = manet_sim.simulate(manet_sim.load_scenario(sys.argv[1]));"
       "print(s.summary['fingerprint'], s.summary['feasible'], s.summary['collisions'])")


def _kernel_available(name: str) -> str | None:
    """None if OpenBLAS runs kernel ``name`` here, else why not."""
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, str(ROOT / ".ci" / "blas_kernel.py"), name],
                          capture_output=True, text=True)
    return None if proc.returncode == 0 else proc.stdout.strip() or "unavailable"


@pytest.mark.parametrize("scenario", ["tests/golden/planner-pair.yaml",
                                      "scenarios/paper-4-robots.yaml"])
def test_the_safe_planner_gives_the_same_bits_under_every_blas_kernel(scenario):
    """The safe planner's arithmetic avoids BLAS (core.bezier.mul, DAQP's own
    linear algebra), so its runs, plans included, are identical under every
    OpenBLAS kernel the CPU has, not only within a tolerance."""
    import subprocess
    import sys
    got = {}
    for kernel in KERNELS:
        if _kernel_available(kernel) is None:
            env = {**os.environ, "OPENBLAS_CORETYPE": kernel}
            out = subprocess.run([sys.executable, "-c", RUN, str(ROOT / scenario)], env=env,
                                 capture_output=True, text=True, cwd=ROOT, timeout=300)
            assert out.returncode == 0, out.stderr
            got[kernel] = out.stdout.split()
    if len(got) < 2:
        pytest.skip(f"fewer than two of {KERNELS} run on this CPU")
    assert len({tuple(v) for v in got.values()}) == 1, got
