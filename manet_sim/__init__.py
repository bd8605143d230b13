"""manet-sim: decentralized receding-horizon planning for robot teams over a
simulated mobile ad hoc network.

    >>> import manet_sim
    >>> scenario = manet_sim.load_scenario("scenarios/paper-4-robots.yaml")
    >>> result = manet_sim.simulate(dataclasses.replace(scenario, algorithm="direct"))
    >>> result.summary["travel_time_s"]
"""

from .pipeline import Result, simulate
from .scenario import Scenario, ScenarioError, load_scenario

__version__ = "0.1.0"
__all__ = ["Result", "Scenario", "ScenarioError", "load_scenario", "simulate", "__version__"]
