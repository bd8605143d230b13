"""The safe planner's pure parts, without SimPy: the plan as a QP
(core.corridor), the separating lines (core.separation) and one round's
decision (core.safe_round)."""

import numpy as np
import pytest

from manet_sim.core.corridor import Problem, solve
from manet_sim.core.motion import direct_trajectory
from manet_sim.core.safe_round import Neighbour, RoundInputs, SafeConfig, decide
from manet_sim.core.separation import canonical
from manet_sim.core.trajectory import resting

R = 0.15
CONFIG = SafeConfig(horizon=2.0, knots=8, leash=1.1)


def dense(traj, t0, t1, n=4001):
    return traj.sample(np.linspace(t0, t1, n))


def gap(a, b, t0, t1):
    pa, pb = dense(a, t0, t1)[0], dense(b, t0, t1)[0]
    return float(np.hypot(*(pa - pb).T).min())


def test_a_plan_ends_at_rest_within_its_limits_and_its_leash():
    pb = Problem(0.0, np.zeros(2), np.array([0.6, 0.0]), np.zeros(2), np.array([9.0, 1.0]),
                 2.0, 8, 1.0, 1.0, R, leash=1.1)
    sol = solve(pb)
    assert sol.ok
    p, v, a = dense(sol.trajectory, 0.0, 2.0)
    assert np.allclose(sol.trajectory.state(0.0)[1], [0.6, 0.0])
    assert np.hypot(*v.T).max() <= 1.0 + 1e-6 and np.hypot(*a.T).max() <= 1.0 + 1e-6
    assert np.allclose(sol.trajectory.end_state_moving()[1], 0.0, atol=1e-9)  # at rest
    length = np.hypot(*np.diff(p, axis=0).T).sum()
    assert length <= 1.1 + 1e-6
    assert p[-1, 0] > 0.8  # it does go towards the goal


def crossing_pair():
    """Two committed trajectories that cross the same point 1.5 s apart."""
    a = direct_trajectory([-2.0, 0.0], [2.0, 0.0], 1.0, 1.0, t0=0.0)
    b = direct_trajectory([0.0, -2.0], [0.0, 2.0], 1.0, 1.0, t0=1.5)
    return a, b


def test_a_committed_pair_satisfies_its_own_lines_and_the_sides_never_overlap():
    a, b = crossing_pair()
    assert gap(a, b, 0.0, 10.0) > 2 * R  # they do not meet: b comes later
    la = canonical(0, 1, a, b, R, R, 0.0, 1e-3)
    lb = canonical(1, 0, b, a, R, R, 0.0, 1e-3)
    assert la is not None and lb is not None and len(la) == len(lb)
    for x, y in zip(la, lb):
        assert np.array_equal(x.normal, -y.normal) and np.array_equal(x.split, -y.split)
        ts = np.linspace(x.t0, min(x.t1, 12.0), 50)
        c = np.polyval(x.split[::-1], ts - x.t0)
        pa, pb = a.sample(ts)[0], b.sample(ts)[0]
        assert np.all(pa @ x.normal >= c + R - 1e-9)   # a on its side
        assert np.all(pb @ x.normal <= c - R + 1e-9)   # b on the other


def test_two_robots_that_both_replan_stay_apart_whatever_each_decides():
    # head-on, each committed to braking short of the other
    a = direct_trajectory([0.0, 0.0], [1.2, 0.0], 1.0, 1.0, t0=0.0)
    b = direct_trajectory([3.0, 0.02], [1.8, 0.02], 1.0, 1.0, t0=0.0)
    t0 = 0.5

    def inputs(me, own, other, goal):
        nb = Neighbour(1 - me, R, 3.0, other, other, 0, True)
        return RoundInputs(me, 1, t0, own, np.asarray(goal), R, 1.0, 1.0, (nb,), (), CONFIG)

    da = decide(inputs(0, a, b, [3.0, 0.0]))
    db = decide(inputs(1, b, a, [0.0, 0.0]))
    assert da.status == "ok" and db.status == "ok" and da.avoided == (1,)
    for x, y in ((da.trajectory, db.trajectory), (da.trajectory, b), (a, db.trajectory)):
        assert gap(x, y, t0, t0 + 6.0) >= 2 * R


def test_a_neighbour_that_should_have_been_heard_keeps_the_robot_on_its_trajectory():
    own = resting([0.0, 0.0], 0.0)
    silent = Neighbour(1, R, 3.0, None, resting([1.0, 0.0], 0.0), 0, True)
    d = decide(RoundInputs(0, 2, 1.25, own, np.array([5.0, 0.0]), R, 1.0, 1.0, (silent,),
                           (), CONFIG))
    assert d.status == "blocked" and d.blocked_by == (1,) and d.trajectory is own


def test_a_neighbour_out_of_range_is_left_to_the_leash_and_a_long_silent_one_is_frozen():
    own = resting([0.0, 0.0], 0.0)
    far = Neighbour(1, R, 3.0, None, resting([6.0, 0.0], 0.0), 0, False)
    d = decide(RoundInputs(0, 2, 1.25, own, np.array([5.0, 0.0]), R, 1.0, 1.0, (far,), (),
                           CONFIG))
    assert d.status == "ok" and d.avoided == () and d.frozen == ()
    crashed = Neighbour(1, R, 3.0, None, resting([1.0, 0.0], 0.0), 0, True)
    d = decide(RoundInputs(0, 6, 3.25, own, np.array([5.0, 0.0]), R, 1.0, 1.0, (crashed,), (),
                           CONFIG))
    assert d.status == "ok" and d.frozen == (1,)
    assert gap(d.trajectory, resting([1.0, 0.0], 0.0), 3.25, 8.0) >= 2 * R


@pytest.mark.parametrize("knots", [4, 8])
def test_the_committed_trajectory_is_always_a_feasible_next_plan(knots):
    """Recursive feasibility: the rest of the last plan, shifted by a round,
    meets the next round's constraints, so a QP that finds nothing better
    still has it."""
    pb = Problem(0.0, np.zeros(2), np.array([0.8, 0.0]), np.zeros(2), np.array([9.0, 0.0]),
                 2.0, knots, 1.0, 1.0, R, leash=1.1)
    first = solve(pb)
    p, v, a = first.trajectory.state(0.5)
    nxt = solve(Problem(0.5, p, v, a, np.array([9.0, 0.0]), 2.0, knots, 1.0, 1.0, R,
                        leash=1.1))
    assert first.ok and nxt.ok
