"""manet-sim: decentralized receding-horizon planning for robot teams over a
simulated mobile ad hoc network.

    import dataclasses, manet_sim
    scenario = manet_sim.load_scenario("scenarios/paper-4-robots.yaml")
    result = manet_sim.simulate(dataclasses.replace(scenario, algorithm="direct"))
    result.summary["travel_time_s"], result.trace.pos.shape

The public names are imported on first use, so that importing the pure core
(``manet_sim.core``) pulls in neither simpy nor yaml.
"""

__version__ = "0.1.0"
__all__ = ["Result", "Scenario", "ScenarioError", "load_scenario", "simulate", "__version__"]


def __getattr__(name: str):
    if name in ("Result", "simulate"):
        from . import pipeline
        return getattr(pipeline, name)
    if name in ("Scenario", "ScenarioError", "load_scenario"):
        from . import scenario
        return getattr(scenario, name)
    raise AttributeError(f"module 'manet_sim' has no attribute {name!r}")
