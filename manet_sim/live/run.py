"""One live run: the simulation's world on ``LiveEnv`` with ``SocketRadio``."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass

from ..metrics import summarize
from ..pipeline import Result
from ..scenario.model import Scenario
from ..world.simulation import World
from .channel import LiveStats, SocketRadio, close_sockets, open_sockets
from .clock import LiveEnv


@dataclass(frozen=True)
class LiveRun:
    result: Result
    interrupted: bool  # stopped by a cancel (Ctrl-C) before the run ended


TRANSIT = 0.005  # s of wall-clock time allowed for a datagram's real trip and the loop's lag


def run_live(scenario: Scenario, speed: float = 1.0) -> LiveRun:
    """Run ``scenario`` live at ``speed`` times wall-clock time, in a fresh
    event loop. Ctrl-C stops it early; what ran until then is measured and
    returned (``interrupted``)."""
    return asyncio.run(live(scenario, speed))


async def live(scenario: Scenario, speed: float = 1.0) -> LiveRun:
    """``run_live`` inside a running loop.

    The `safe` planner waits a delay bound for its neighbours' plans before
    it decides; here that bound also allows TRANSIT of wall-clock time (so
    TRANSIT x speed simulated) for the datagram's real trip through the
    channel and for the loop being busy with another robot's solve. A
    datagram later than that counts as lost, which the protocol tolerates.
    A clock tick the loop reaches late (up to half a period) still runs.
    """
    _warm_up(scenario)
    loop = asyncio.get_running_loop()
    env = LiveEnv(loop, speed, initial_time=-scenario.time.Ts)
    late = 0.5 * min(scenario.time.Ts, scenario.time.Tc, scenario.time.beacon_period)
    world = World(env, scenario, SocketRadio, extra_delay=TRANSIT * speed, late=late)
    radio: SocketRadio = world.radio
    radio.stats = LiveStats(speed)
    radio.ids = scenario.ids
    radio.index_of = world.index_of
    radio.agents = world.agents
    channel = await open_sockets(radio, len(scenario.robots))
    interrupted = False
    try:
        await env.until(world.start())
    except asyncio.CancelledError:
        interrupted = True
    finally:
        env.close()
        await close_sockets(radio, channel)
    trace = world.freeze()
    summary = summarize(trace, scenario=scenario.name, algorithm=scenario.algorithm,
                        seed=scenario.seed)
    overruns = sum(row[-1] for row in trace.rounds.rows)
    summary["live"] = radio.stats.to_dict(overruns, interrupted)
    return LiveRun(Result(scenario, trace, summary), interrupted)


def _warm_up(scenario: Scenario) -> None:
    """Do once, before the clock starts, what the first solve would do
    (imports, cached structures), so that it does not overrun round 0."""
    import numpy as np

    if scenario.algorithm == "direct":
        return
    if scenario.planner.profile == "safe":
        from ..core.corridor import Problem, solve
        solve(Problem(0.0, np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2), scenario.time.Tp,
                      scenario.planner.knots, 1.0, 1.0, 0.1, leash=1.0))
    else:
        import scipy.optimize  # noqa: F401 - the paper profile's SLSQP
