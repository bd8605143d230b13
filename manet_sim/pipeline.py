"""scenario -> world -> trace -> metrics: one call for one run."""

from __future__ import annotations

from dataclasses import dataclass

from .metrics import summarize
from .scenario.model import Scenario
from .trace import Trace
from .world import run_world


@dataclass(frozen=True)
class Result:
    scenario: Scenario
    trace: Trace
    summary: dict


def simulate(scenario: Scenario) -> Result:
    """Run ``scenario`` once and measure it.

    Raises ``manet_sim.world.AlgorithmUnavailable`` for an algorithm this
    build cannot run.
    """
    trace = run_world(scenario)
    summary = summarize(trace, scenario=scenario.name, algorithm=scenario.algorithm,
                        seed=scenario.seed)
    return Result(scenario, trace, summary)
