"""Metrics on small hand-made traces whose answers are worked out by hand."""

import numpy as np
import pytest

from manet_sim.checks import layer_stretch, layer_stretch_reference
from manet_sim.metrics import (
    arrival_times,
    broken_chains,
    disconnected,
    disconnected_reference,
    failure_pct,
    proximity,
    summarize,
    travel_time,
    window,
)
from manet_sim.trace import NO_ACCESS, NO_LAYER, Trace


def make_trace(t, pos, goal, *, radius=0.15, comm_range=3.0, leader=0, layer=None, access=None,
               tol=0.05, t_max=None, vel=None):
    t = np.asarray(t, float)
    pos = np.asarray(pos, float)
    k, n, _ = pos.shape
    return Trace(
        ids=tuple(range(n)), t=t, pos=pos,
        vel=np.zeros_like(pos) if vel is None else np.asarray(vel, float), acc=np.zeros_like(pos),
        layer=np.full((k, n), NO_LAYER) if layer is None else np.asarray(layer),
        access=np.full((k, n), NO_ACCESS) if access is None else np.asarray(access),
        stamp=np.zeros((k, n, 3), int), alive=np.ones((k, n), bool),
        leader=np.full(k, leader), goal=np.asarray(goal, float),
        radius=np.full(n, radius), comm_range=np.full(n, comm_range),
        max_speed=np.full(n, 1.0), max_accel=np.full(n, 1.0),
        goal_tolerance=tol, t_max=float(t[-1]) if t_max is None else t_max)


def along_x(*rows):
    """Positions (K, N, 2) from per-sample x coordinates, y = 0."""
    return [[[x, 0.0] for x in row] for row in rows]


def test_arrival_is_interpolated_between_samples():
    # robot 0: distance to goal 1.0, 0.5, 0.1, 0.0, 0.0 -> crosses 0.05 halfway
    # between t = 0.5 and t = 0.75; robot 1 sits on its goal throughout.
    tr = make_trace([0, 0.25, 0.5, 0.75, 1.0], along_x([0, 5], [0.5, 5], [0.9, 5], [1, 5], [1, 5]),
                    goal=[[1, 0], [5, 0]])
    arr = arrival_times(tr)
    assert arr == pytest.approx([0.625, 0.0])
    assert travel_time(arr) == pytest.approx(0.625)


def test_a_robot_that_leaves_its_goal_arrives_only_when_it_stays():
    # distance 0, 0, 0.2, 0, 0: arrival is on the way back, (0.2-0.05)/0.2 of a step after t=0.5
    tr = make_trace([0, 0.25, 0.5, 0.75, 1.0], along_x([1], [1], [1.2], [1], [1]), goal=[[1, 0]])
    assert arrival_times(tr) == pytest.approx([0.5 + 0.75 * 0.25])


def test_a_robot_away_at_the_end_has_not_arrived():
    tr = make_trace([0, 1, 2], along_x([0, 5], [0.5, 5], [0.9, 5]), goal=[[1, 0], [5, 0]])
    arr = arrival_times(tr)
    assert arr == [None, 0.0] and travel_time(arr) is None


def test_comm_failure_counts_relays_and_only_the_window():
    # leader 0 at x=0, robot 1 at x=2 (in range), robot 2 at x=4.5: reached
    # through robot 1 in the first two samples, 6+ m from both in the last two.
    pos = along_x([0, 2, 4.5], [0, 2, 4.5], [0, 2, 8], [0, 2, 9])
    tr = make_trace([0, 1, 2, 3], pos, goal=[[0, 0], [2, 0], [20, 0]], t_max=4.0)
    failed = disconnected(tr)
    assert failed.tolist() == [[False, False, False]] * 2 + [[False, False, True]] * 2
    mean, per = failure_pct(failed, tr.leader)
    assert per == [None, 0.0, 50.0] and mean == pytest.approx(25.0)
    assert window(tr, 2.0).tolist() == [0, 1]  # samples standing for [0, 2)
    assert window(tr, 0.0).tolist() == [0]
    s = summarize(tr, scenario="hand", algorithm="direct", seed=0)
    assert s["travel_time_s"] is None and s["comm_failure_pct"] == pytest.approx(25.0)
    assert not s["feasible"]


def test_links_use_the_smaller_range():
    pos = along_x([0, 2.5])
    tr = make_trace([0], pos, goal=[[0, 0], [2.5, 0]])
    tr.comm_range[:] = [3.0, 2.0]
    assert disconnected(tr).tolist() == [[False, True]]


def test_connectivity_by_csgraph_is_the_networkx_answer():
    # random teams at the edge of connectivity, some robots down, the leader
    # moving around, mixed radio ranges: every sample, both agree robot by robot
    rng = np.random.default_rng(7)
    k, n = 60, 24
    pos = rng.uniform(0, 12, size=(k, n, 2))
    tr = make_trace(np.arange(k) * 0.1, pos, goal=np.zeros((n, 2)))
    tr.comm_range[:] = rng.uniform(2.0, 3.5, n)
    tr.alive[:] = rng.random((k, n)) > 0.1
    tr.leader[:] = rng.integers(0, n, k)
    fast, slow = disconnected(tr), disconnected_reference(tr)
    assert np.array_equal(fast, slow)
    assert fast.any() and not fast.all()  # both kinds of answer occur


def test_layer_stretch_by_csgraph_is_the_networkx_answer():
    # random routing states (access chains with loops and dead ends, two
    # stamps, layers off by a hop or two) over random teams with robots down
    # and the leader moving: the batched BFS and the per-sample networkx one
    # give the same summary
    rng = np.random.default_rng(11)
    k, n = 80, 20
    pos = rng.uniform(0, 10, size=(k, n, 2))
    leader = rng.integers(0, n, k)
    access = np.full((k, n), NO_ACCESS)
    layer = np.zeros((k, n), int)
    for row in range(k):  # a random tree rooted at the leader, then 10 % of links broken
        order = [int(leader[row])] + [i for i in rng.permutation(n).tolist() if i != leader[row]]
        for pos_i, i in enumerate(order[1:], 1):
            access[row, i] = order[rng.integers(0, pos_i)]
            layer[row, i] = layer[row, access[row, i]] + 1
        broken = rng.random(n) < 0.1
        access[row, broken] = rng.integers(-1, n, int(broken.sum()))
        access[row, leader[row]] = NO_ACCESS
    layer = layer + rng.integers(-1, 3, size=(k, n))
    tr = make_trace(np.arange(k) * 0.1, pos, goal=np.zeros((n, 2)), layer=layer, access=access)
    tr.comm_range[:] = rng.uniform(2.0, 3.5, n)
    tr.alive[:] = rng.random((k, n)) > 0.1
    tr.leader[:] = leader
    tr.stamp[:] = rng.integers(0, 2, size=(k, n, 1)) * np.array([1, 0, 0])
    fast, slow = layer_stretch(tr), layer_stretch_reference(tr)
    assert fast == slow
    assert fast["compared"] > 50 and 0 < fast["stretched_pct"] < 100  # both kinds occur
    samples = np.arange(10, 50, 3)
    assert layer_stretch(tr, samples) == layer_stretch_reference(tr, samples)


def test_min_distance_pair_and_collisions():
    # robots 0 and 1 come to 0.25 m apart at t = 1 (closer than 0.15 + 0.15);
    # robot 2 stays 0.5 m from robot 1 at best.
    pos = along_x([0, 1, 1.5], [0, 0.25, 0.75], [0, 1, 1.5])
    d, pair, t, collided = proximity(make_trace([0, 1, 2], pos, goal=[[0, 0]] * 3))
    assert d == pytest.approx(0.25) and pair == (0, 1) and t == 1.0
    assert collided == {(0, 1)}
    d, pair, _, collided = proximity(make_trace([0], along_x([0, 0.3, 5]), goal=[[0, 0]] * 3))
    assert d == pytest.approx(0.3) and collided == set()  # touching is not closer


def test_access_chains_break_on_missing_links_and_loops():
    layer = [[0, 1, 2], [0, 1, 2], [0, 1, 1]]
    access = [[NO_ACCESS, 0, 1], [NO_ACCESS, 0, NO_ACCESS], [NO_ACCESS, 2, 1]]
    tr = make_trace([0, 1, 2], along_x([0, 1, 2], [0, 1, 2], [0, 1, 2]), goal=[[0, 0]] * 3, layer=layer, access=access)
    assert broken_chains(tr).tolist() == [[False, False, False], [False, False, True],
                                          [False, True, True]]
    assert broken_chains(make_trace([0], along_x([0, 1]), goal=[[0, 0]] * 2)) is None


def test_speed_and_accel_limits_make_a_run_infeasible():
    pos = along_x([0], [1])
    tr = make_trace([0, 1], pos, goal=[[1, 0]], vel=[[[1.5, 0]], [[0, 0]]])
    s = summarize(tr, scenario="hand", algorithm="direct", seed=0)
    assert s["max_speed"] == 1.5 and s["limits_exceeded"] == [0] and not s["feasible"]
