"""One run: build the SimPy world from a scenario, run it, return the trace.

Everything a run needs lives in objects created here (one Environment per
run, no module-level state), so runs can go side by side in one process.
"""

from __future__ import annotations

import numpy as np
import simpy

from ..core.geometry import squared_distances
from ..core.motion import direct_trajectory
from ..core.trajectory import resting
from ..scenario.model import Scenario
from ..trace import NO_ACCESS, NO_LAYER, Trace, TraceRecorder
from .kinematics import Kinematics
from .radio import Radio
from .robot import RobotAgent

AVAILABLE_ALGORITHMS = ("direct",)
AT_REST = 1e-3  # m/s; a robot slower than this counts as stopped


class AlgorithmUnavailable(ValueError):
    """The scenario asks for an algorithm this build cannot run yet."""


def run_world(scenario: Scenario) -> Trace:
    """Run ``scenario`` once in a fresh SimPy environment; return its trace."""
    if scenario.algorithm not in AVAILABLE_ALGORITHMS:
        raise AlgorithmUnavailable(
            f"'{scenario.algorithm}' is not available in this build "
            f"(available: {', '.join(AVAILABLE_ALGORITHMS)})")
    robots = scenario.robots
    n = len(robots)
    env = simpy.Environment()
    recorder = TraceRecorder(n)
    kinematics = Kinematics(env, n)
    for i, r in enumerate(robots):
        kinematics.follow(i, resting(r.start))
    comm_range = np.array([r.params.comm_range for r in robots])
    sensor_range = np.array([r.params.sensor_range for r in robots])
    radio = Radio(env, kinematics, comm_range, scenario.radio.delay, scenario.radio.loss,
                  scenario.seed, recorder.messages)

    def sensed(i: int) -> int:
        """How many robots robot i's sensors detect now."""
        d2 = squared_distances(kinematics.positions(), i)
        return int(np.count_nonzero(d2 <= sensor_range[i] ** 2)) - 1

    agents = [RobotAgent(env, i, r, radio, kinematics, sensed) for i, r in enumerate(robots)]
    for agent, r in zip(agents, robots):
        mover = direct_trajectory(r.start, r.goal, r.params.max_speed, r.params.max_accel)
        env.process(agent.run(mover, scenario.time.beacon_period))
    sampler = env.process(_sampler(env, scenario, kinematics, agents, recorder))
    env.run(until=sampler)

    return recorder.freeze(
        ids=scenario.ids,
        goal=np.array([r.goal for r in robots]),
        radius=np.array([r.params.radius for r in robots]),
        comm_range=comm_range,
        max_speed=np.array([r.params.max_speed for r in robots]),
        max_accel=np.array([r.params.max_accel for r in robots]),
        goal_tolerance=scenario.goal_tolerance,
        t_max=scenario.time.t_max,
    )


def _sampler(env: simpy.Environment, scenario: Scenario, kinematics: Kinematics,
             agents: list[RobotAgent], recorder: TraceRecorder):
    """Process: sample every robot each sample_step until t_max, or until the
    team has arrived, stopped and lingered."""
    step, t_max, linger = scenario.time.sample_step, scenario.time.t_max, scenario.time.linger
    goals = np.array([r.goal for r in scenario.robots])
    tol2 = scenario.goal_tolerance ** 2
    leader = scenario.leader_index
    no_layer = np.full(len(agents), NO_LAYER)
    no_access = np.full(len(agents), NO_ACCESS)
    last = int(np.floor(t_max / step + 1e-9))
    done_at = None
    for k in range(last + 1):
        t = k * step
        yield env.timeout(max(t - env.now, 0.0))
        p, v, a = kinematics.state()
        recorder.sample(t, p, v, a, no_layer, no_access, leader)
        if done_at is None:
            d2 = ((p - goals) ** 2).sum(axis=1)
            speed2 = (v ** 2).sum(axis=1)
            if np.all(d2 <= tol2) and np.all(speed2 <= AT_REST ** 2):
                done_at = t
        if done_at is not None and t >= done_at + linger - 1e-9:
            return
