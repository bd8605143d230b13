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
    env = simpy.Environment(initial_time=-scenario.time.Ts)
    world = World(env, scenario, Radio, probe=probe)
    env.run(until=world.start())
    return world.freeze()


class World:
    """The robots, the medium and the sampler of one run, on any environment
    that offers SimPy's ``now``, ``timeout``, ``event``, ``any_of`` and
    ``process`` (a ``simpy.Environment``, or live mode's clock), with
    ``radio_type`` carrying the messages (``Radio``, or one over sockets).
    ``extra_delay`` (s) is added to the delay bound the `safe` planner
    assumes: live mode's allowance for real transit and scheduling; ticks
    found up to ``late`` (s) overdue still run (``robot.periodic``); the
    `safe` planner stops waiting ``reserve`` (s) before its commit instant."""

    def __init__(self, env, scenario: Scenario, radio_type,
                 probe: Callable[[float, RoutingTable], None] | None = None,
                 extra_delay: float = 0.0, late: float = 0.0, reserve: float = 0.0):
        if scenario.algorithm not in AVAILABLE_ALGORITHMS:
            raise AlgorithmUnavailable(
                f"'{scenario.algorithm}' is not available in this build "
                f"(available: {', '.join(AVAILABLE_ALGORITHMS)})")
        self.env = env
        self.scenario = scenario
        self.late = late
        robots = scenario.robots
        n = len(robots)
        Ts = scenario.time.Ts
        self.recorder = recorder = TraceRecorder(n)
        self.kinematics = kinematics = Kinematics(env, n)
        for i, r in enumerate(robots):
            kinematics.follow(i, resting(r.start, -Ts))
        self.comm_range = comm_range = np.array([r.params.comm_range for r in robots])
        sensor_range = np.array([r.params.sensor_range for r in robots])
        self.radio = radio = radio_type(
            env, kinematics, comm_range, scenario.radio.delay, scenario.radio.loss,
            scenario.seed, recorder.messages, burst=scenario.radio.burst,
            jitter=scenario.radio.jitter)

        def sensed(i: int) -> np.ndarray:
            """The robots robot i's sensors detect now (indices)."""
            d2 = squared_distances(kinematics.positions(), i)
            found = np.flatnonzero(d2 <= sensor_range[i] ** 2)
            return found[found != i]

        ids = scenario.ids
        self.index_of = index_of = {rid: i for i, rid in enumerate(ids)}
        self.table = table = RoutingTable(n, probe=(lambda: probe(env.now, table)) if probe
                                          else None)
        rc = scenario.routing
        self.agents = agents = []
        for r in robots:
            router = Router(r.id, ids, scenario.leader, Ts, timeout=rc.timeout,
                            election=rc.election)
            agents.append(RobotAgent(env, len(agents), r, radio, kinematics, router, table,
                                     index_of, sensed, hop_delay=rc.hop_delay))
        if scenario.algorithm != "direct":
            if scenario.planner.profile == "safe":
                leash, bound = team_leash(scenario), delay_bound(scenario) + extra_delay
                for agent in agents:
                    agent.planner = SafeRoundPlanner(agent, scenario, sensed, agents,
                                                     recorder.rounds, leash, bound)
                    agent.planner.reserve = reserve
            else:
                for agent in agents:
                    agent.planner = RoundPlanner(agent, scenario, sensed, agents, recorder.rounds)

    def start(self):
        """Start every robot, the scenario's events and the sampler; returns
        the sampler's process, which ends when the run does."""
        env, scenario = self.env, self.scenario
        for agent in self.agents:
            env.process(agent.run(scenario.time.Ts, scenario.time.beacon_period,
                                  scenario.time.Tc, depart_at=0.0, late=self.late))
        if scenario.events:
            env.process(_events(env, scenario, self.agents, self.index_of))
        return env.process(_sampler(env, scenario, self.kinematics, self.table, self.recorder))

    def freeze(self) -> Trace:
        robots = self.scenario.robots
        return self.recorder.freeze(
            ids=self.scenario.ids,
            goal=np.array([r.goal for r in robots]),
            radius=np.array([r.params.radius for r in robots]),
            comm_range=self.comm_range,
            max_speed=np.array([r.params.max_speed for r in robots]),
            max_accel=np.array([r.params.max_accel for r in robots]),
            goal_tolerance=self.scenario.goal_tolerance,
            t_max=self.scenario.time.t_max,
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
    team has been at its goals and at rest for ``linger`` on end."""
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
        d2 = ((p - goals) ** 2).sum(axis=1)
        speed2 = (v ** 2).sum(axis=1)
        if np.all(d2 <= tol2) and np.all(speed2 <= AT_REST ** 2):
            if done_at is None:
                done_at = t
        else:
            done_at = None  # a robot set off again (or left its goal): linger afresh later
        if done_at is not None and t >= done_at + linger - 1e-9:
            return
