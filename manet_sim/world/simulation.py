"""One run: build the SimPy world from a scenario, run it, return the trace.

Everything a run needs lives in objects created here (one Environment per
run, no module-level state), so runs can go side by side in one process.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import simpy

from ..core.geometry import squared_distances
from ..core.routing import Router
from ..core.trajectory import resting
from ..scenario.model import ALGORITHMS, Scenario
from ..trace import Trace, TraceRecorder
from .kinematics import Kinematics
from .planning import RoundPlanner
from .radio import Radio
from .safe_planning import SafeRoundPlanner, delay_bound, team_leash
from .robot import RobotAgent, RoutingTable

AVAILABLE_ALGORITHMS = ALGORITHMS
AT_REST = 1e-2  # m/s; a robot slower than this counts as stopped


class AlgorithmUnavailable(ValueError):
    """The scenario asks for an algorithm this build cannot run."""


def run_world(scenario: Scenario, *, probe: Callable[[float, RoutingTable], None] | None = None
              ) -> Trace:
    """Run ``scenario`` once in a fresh SimPy environment; return its trace.

    ``probe(t, table)``, when given, is called after every change of any
    robot's routing state, with the routing table of the whole team (for
    checks "at every instant"; it must not change anything).

    The network is switched on one routing period before the mission: at
    t = -Ts the robots stand at their starts, beacon and run a first routing
    round, so that at t = 0 every robot in reach already has a layer (the
    paper's initial state, Fig. 2). Robots set off at t = 0; the trace starts
    there.
    """
    if scenario.algorithm not in AVAILABLE_ALGORITHMS:
        raise AlgorithmUnavailable(
            f"'{scenario.algorithm}' is not available in this build "
            f"(available: {', '.join(AVAILABLE_ALGORITHMS)})")
    robots = scenario.robots
    n = len(robots)
    Ts = scenario.time.Ts
    env = simpy.Environment(initial_time=-Ts)
    recorder = TraceRecorder(n)
    kinematics = Kinematics(env, n)
    for i, r in enumerate(robots):
        kinematics.follow(i, resting(r.start, -Ts))
    comm_range = np.array([r.params.comm_range for r in robots])
    sensor_range = np.array([r.params.sensor_range for r in robots])
    radio = Radio(env, kinematics, comm_range, scenario.radio.delay, scenario.radio.loss,
                  scenario.seed, recorder.messages, burst=scenario.radio.burst,
                  jitter=scenario.radio.jitter)

    def sensed(i: int) -> np.ndarray:
        """The robots robot i's sensors detect now (indices)."""
        d2 = squared_distances(kinematics.positions(), i)
        found = np.flatnonzero(d2 <= sensor_range[i] ** 2)
        return found[found != i]

    ids = scenario.ids
    index_of = {rid: i for i, rid in enumerate(ids)}
    table = RoutingTable(n, probe=(lambda: probe(env.now, table)) if probe else None)
    rc = scenario.routing
    agents = []
    for i, r in enumerate(robots):
        router = Router(r.id, ids, scenario.leader, Ts, timeout=rc.timeout, election=rc.election)
        agents.append(RobotAgent(env, i, r, radio, kinematics, router, table, index_of, sensed,
                                 hop_delay=rc.hop_delay))
    if scenario.algorithm != "direct":
        if scenario.planner.profile == "safe":
            leash, bound = team_leash(scenario), delay_bound(scenario)
            for agent in agents:
                agent.planner = SafeRoundPlanner(agent, scenario, sensed, agents,
                                                 recorder.rounds, leash, bound)
        else:
            for agent in agents:
                agent.planner = RoundPlanner(agent, scenario, sensed, agents, recorder.rounds)
    for agent in agents:
        env.process(agent.run(Ts, scenario.time.beacon_period, scenario.time.Tc, depart_at=0.0))
    if scenario.events:
        env.process(_events(env, scenario, agents, index_of))
    sampler = env.process(_sampler(env, scenario, kinematics, table, recorder))
    env.run(until=sampler)

    return recorder.freeze(
        ids=ids,
        goal=np.array([r.goal for r in robots]),
        radius=np.array([r.params.radius for r in robots]),
        comm_range=comm_range,
        max_speed=np.array([r.params.max_speed for r in robots]),
        max_accel=np.array([r.params.max_accel for r in robots]),
        goal_tolerance=scenario.goal_tolerance,
        t_max=scenario.time.t_max,
    )


def _events(env: simpy.Environment, scenario: Scenario, agents: list[RobotAgent], index_of: dict):
    """Process: apply the scenario's events at their times, in the order written."""
    for ev in sorted(scenario.events, key=lambda e: e.t):
        yield env.timeout(max(ev.t - env.now, 0.0))
        agent = agents[index_of[ev.robot]]
        if ev.action == "fail":
            agent.fail(ev.mode)
        elif ev.action == "recover":
            agent.recover()
        elif ev.action == "leader_change":
            agent.become_leader()


def _sampler(env: simpy.Environment, scenario: Scenario, kinematics: Kinematics,
             table: RoutingTable, recorder: TraceRecorder):
    """Process: sample every robot each sample_step until t_max, or until the
    team has arrived, stopped and lingered."""
    step, t_max, linger = scenario.time.sample_step, scenario.time.t_max, scenario.time.linger
    goals = np.array([r.goal for r in scenario.robots])
    tol2 = scenario.goal_tolerance ** 2
    last = int(np.floor(t_max / step + 1e-9))
    done_at = None
    for k in range(last + 1):
        t = k * step
        yield env.timeout(max(t - env.now, 0.0))
        p, v, a = kinematics.state()
        recorder.sample(t, p, v, a, table.layer, table.access, table.stamp, table.alive,
                        table.acting_leader())
        if done_at is None:
            d2 = ((p - goals) ** 2).sum(axis=1)
            speed2 = (v ** 2).sum(axis=1)
            if np.all(d2 <= tol2) and np.all(speed2 <= AT_REST ** 2):
                done_at = t
        if done_at is not None and t >= done_at + linger - 1e-9:
            return
