"""manet-sim: decentralized receding-horizon planning for robot teams over a
simulated mobile ad hoc network.

    import dataclasses, manet_sim
    scenario = manet_sim.load_scenario("scenarios/paper-4-robots.yaml")
    result = manet_sim.simulate(dataclasses.replace(scenario, algorithm="direct"))
    result.summary["travel_time_s"], result.trace.pos.shape

The public names are imported on first use, so that importing the pure core
(``manet_sim.core``) pulls in neither simpy nor yaml.
"""

import os as _os

# Linear algebra on one thread: OpenBLAS gives last-digit differences between
# thread counts, and a result must not depend on the machine (or on a Dask
# worker's settings). The planner's problems are far too small to gain from
# threads. This only takes effect when manet_sim is imported before numpy;
# the command line and sweep workers always do that.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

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
