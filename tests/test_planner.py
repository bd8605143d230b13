"""The planner (paper §5, Algorithms 3–4): the pure problem P_n, the
ordering, the round protocol over the radio, and the paper's scenario 1."""

import csv
import dataclasses
import io
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import manet_sim
from manet_sim.scenario.model import PROFILE_DEFAULTS
from manet_sim.core.bspline import initial_points, to_trajectory, weights
from manet_sim.core.motion import direct_trajectory
from manet_sim.core.ordering import Rank, collision_conflicts
from manet_sim.core.planner import Problem, solve
from manet_sim.core.trajectory import resting
from manet_sim.report import rounds_csv

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"


def tuned(scenario, **more):
    """The paper's planner with every addition on: the default before the safe profile."""
    return dataclasses.replace(scenario, planner=dataclasses.replace(
        scenario.planner, **{**PROFILE_DEFAULTS["tuned"], "profile": "tuned", **more}))


def dense(traj, t0, t1, n=2001):
    return traj.sample(np.linspace(t0, t1, n))


# --- B-splines -------------------------------------------------------------------


def test_initial_points_match_the_state_and_weights_match_the_curve():
    p0, v0, a0, h = np.array([1.0, 2.0]), np.array([0.3, -0.4]), np.array([-0.5, 0.2]), 0.5
    control = np.vstack([initial_points(p0, v0, a0, h), np.random.default_rng(0).normal(size=(4, 2))])
    traj = to_trajectory(control, 3.0, 2.0)
    p, v, a = traj.state(3.0)
    assert np.allclose(p, p0) and np.allclose(v, v0) and np.allclose(a, a0)
    w = weights(4, 2.0, 8)
    P, V, A = traj.sample(3.0 + np.asarray(w.tau) - 1e-12 * (w.tau == 2.0))
    assert np.allclose(w.pos @ control, P) and np.allclose(w.vel @ control, V)
    assert np.allclose(w.acc @ control, A)


# --- the problem P_n ------------------------------------------------------------------


def receding(goal, steps, avoid=(), near=(), start=(0.0, 0.0), Tc=0.5, courtesy=()):
    """Run the pure planner alone in a receding-horizon loop; return the
    executed pieces and the solutions."""
    t, (p, v, a) = 0.0, (np.asarray(start, float), np.zeros(2), np.zeros(2))
    warm, pieces, sols = None, [], []
    for _ in range(steps):
        sol = solve(Problem(t, p, v, a, np.asarray(goal, float), 2.0, 4, 1.0, 1.0,
                            avoid=avoid, stay_near=near, courtesy=courtesy), warm)
        assert sol.ok, sol.message
        sols.append(sol)
        pieces.append((t, t + Tc, sol.trajectory))
        t += Tc
        p, v, a = sol.trajectory.state(t)
        warm = sol.trajectory
    return pieces, sols


def test_a_lone_robot_reaches_its_goal_within_its_limits():
    pieces, sols = receding((6.0, 2.0), 24)
    p, v, _ = pieces[-1][2].state(pieces[-1][1])
    assert np.linalg.norm(p - [6.0, 2.0]) < 0.01 and np.linalg.norm(v) < 0.01
    for t0, t1, traj in pieces:
        _, V, A = dense(traj, t0, t1)
        assert np.linalg.norm(V, axis=1).max() <= 1.0 + 1e-9
        assert np.linalg.norm(A, axis=1).max() <= 1.0 + 1e-9
    assert all(s.violation == 0.0 for s in sols)


def test_a_robot_crossing_a_higher_priority_path_keeps_its_distance():
    other = direct_trajectory((4.0, -3.0), (4.0, 3.0), 1.0, 1.0)  # crosses at x = 4
    pieces, _ = receding((8.0, 0.0), 22, avoid=((other, 0.3),))
    closest = min(np.linalg.norm(dense(tr, t0, t1)[0] - other.sample(np.linspace(t0, t1, 2001))[0],
                                 axis=1).min() for t0, t1, tr in pieces)
    assert closest >= 0.3
    assert np.linalg.norm(pieces[-1][2].state(pieces[-1][1])[0] - [8.0, 0.0]) < 0.05


def test_courtesy_keeps_a_berth_from_a_lower_priority_robot_it_may_ignore():
    # a lower-priority robot stands 0.45 m off the straight line; it is no
    # constraint, but the courtesy term (0.3 m beyond contact) steers clear
    bystander = resting((3.0, 0.45), 0.0)

    def closest(**kw):
        pieces, _ = receding((6.0, 0.0), 22, **kw)
        assert np.linalg.norm(pieces[-1][2].state(pieces[-1][1])[0] - [6.0, 0.0]) < 0.05
        return min(np.linalg.norm(dense(tr, t0, t1)[0] - [3.0, 0.45], axis=1).min()
                   for t0, t1, tr in pieces)

    plain, kind = closest(), closest(courtesy=((bystander, 0.3),))
    assert plain < 0.46 and kind > plain + 0.05


def test_a_robot_tied_to_a_moving_access_robot_stays_in_range():
    access = direct_trajectory((0.0, 2.0), (10.0, 2.0), 1.0, 1.0)
    pieces, _ = receding((0.0, -6.0), 20, near=((access, 3.0),))
    worst = max(np.linalg.norm(dense(tr, t0, t1)[0] - access.sample(np.linspace(t0, t1, 2001))[0],
                               axis=1).max() for t0, t1, tr in pieces)
    assert worst <= 3.0


def test_an_infeasible_instance_is_reported_as_failed():
    # the access robot runs off at 5 m/s: nobody limited to 1 m/s keeps up
    runaway = direct_trajectory((0.0, 2.9), (60.0, 2.9), 5.0, 50.0)
    sol = solve(Problem(0.0, np.zeros(2), np.zeros(2), np.zeros(2), np.array([0.0, -5.0]), 2.0, 4,
                        1.0, 1.0, stay_near=((runaway, 3.0),)))
    assert not sol.ok and sol.violation > 1.0
    # a robot sitting where this one already is cannot be kept away from
    sol = solve(Problem(0.0, np.zeros(2), np.zeros(2), np.zeros(2), np.array([5.0, 0.0]), 2.0, 4,
                        1.0, 1.0, avoid=((resting((0.1, 0.0)), 0.3),)))
    assert not sol.ok


# --- Algorithm 3 --------------------------------------------------------------------


def test_ordering_on_a_fixed_table():
    # robot: (layer, neighbour count)
    table = {1: (0, 2), 2: (1, 3), 3: (1, 3), 4: (1, 1), 5: (2, 5)}
    ranks = {r: Rank.of(r, *v) for r, v in table.items()}
    order = sorted(ranks, key=ranks.get)
    assert order == [1, 2, 3, 4, 5]  # layer, then more neighbours, then the lower id
    assert collision_conflicts(ranks[3], {r: ranks[r] for r in (1, 2, 4, 5)}) == [1, 2]
    assert collision_conflicts(ranks[1], {r: ranks[r] for r in (2, 3)}) == []


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.integers(0, 30), st.tuples(st.integers(0, 5), st.integers(0, 8)),
                       min_size=2, max_size=15), st.integers(0, 2**16))
def test_the_wait_graph_of_a_round_is_acyclic(table, seed):
    rng = np.random.default_rng(seed)
    robots = list(table)
    ranks = {r: Rank.of(r, *table[r]) for r in robots}
    g = nx.DiGraph()
    g.add_nodes_from(robots)
    for r in robots:  # each robot senses a random subset and waits for those ranked first
        sensed = [o for o in robots if o != r and rng.random() < 0.5]
        for o in collision_conflicts(ranks[r], {o: ranks[o] for o in sensed}):
            g.add_edge(r, o)
    assert nx.is_directed_acyclic_graph(g)


# --- the round protocol over the radio ------------------------------------------------


def crowd(**changes):
    s = manet_sim.load_scenario(PAPER_4)
    return dataclasses.replace(s, **changes)


def test_rounds_finish_under_30_percent_loss_and_stale_rounds_are_recorded():
    s = crowd(algorithm="adaptive", seed=4, radio=dataclasses.replace(
        manet_sim.load_scenario(PAPER_4).radio, loss=0.3))
    result = manet_sim.simulate(s)
    rows = result.trace.rounds.rows
    rounds = {(r[0], r[1]) for r in rows}
    last = int(round(result.trace.t_end / s.time.Tc))
    for robot in range(4):  # every robot ran every round, none waited past its round
        assert {k for i, k in rounds if i == robot} >= set(range(last))
    assert all(r[3] - r[2] <= s.planner.wait_fraction * s.time.Tc + 1e-9 for r in rows)
    assert result.summary["solver"]["stale_rounds"] > 0
    assert result.summary["solver"]["stale_rounds"] == sum(r[6] > 0 for r in rows)
    assert result.summary["collisions"] == 0


def without_solve_times(text):
    rows = list(csv.DictReader(io.StringIO(text)))
    for r in rows:
        r.pop("solve_ms")
    return rows


def test_same_seed_same_rounds():
    s = crowd(algorithm="adaptive", radio=dataclasses.replace(
        manet_sim.load_scenario(PAPER_4).radio, loss=0.1))
    a, b = manet_sim.simulate(s), manet_sim.simulate(s)
    assert without_solve_times(rounds_csv(a.trace)) == without_solve_times(rounds_csv(b.trace))
    assert np.array_equal(a.trace.pos, b.trace.pos)


# --- scenario 1 of the paper --------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_runs():
    base = manet_sim.load_scenario(PAPER_4)
    return {a: manet_sim.simulate(dataclasses.replace(base, algorithm=a)).summary
            for a in ("direct", "collision-only", "fixed-topology", "adaptive")}


def test_adaptive_keeps_the_team_connected_and_apart(paper_runs):
    s = paper_runs["adaptive"]
    direct = paper_runs["direct"]["travel_time_s"]
    assert s["feasible"] and s["comm_failure_pct"] == 0.0
    assert s["travel_time_s"] <= 1.25 * direct  # the leash of docs/safety.md costs speed
    assert s["min_distance_m"] >= 0.30 and s["collisions"] == 0
    assert s["max_speed"] <= 1.0 + 1e-6 and s["max_accel"] <= 1.0 + 1e-6


def test_collision_only_loses_the_link_about_half_the_time(paper_runs):
    s = paper_runs["collision-only"]
    assert s["feasible"] and 40.0 <= s["comm_failure_pct"] <= 60.0
    direct = paper_runs["direct"]["travel_time_s"]
    assert direct <= s["travel_time_s"] <= 1.25 * direct


def test_fixed_topology_cannot_reach_the_goals(paper_runs):
    s = paper_runs["fixed-topology"]
    assert not s["feasible"] and s["travel_time_s"] is None
    stuck = {r["id"] for r in s["robots"] if r["arrival_s"] is None}
    assert {3, 4} <= stuck  # held by their first access robots, as in the paper


def test_a_robot_with_no_way_out_is_avoided_by_the_robot_ranked_before_it(monkeypatch):
    # Robot 2 crawls (5 cm/s) and sits on the leader's path. Algorithm 3 alone
    # lets the leader ignore it; its distress flag makes the leader swerve.
    doc = {"name": "squeeze", "leader": 1, "algorithm": "collision-only", "time": {"t_max": 14.0},
           "robot_defaults": {"sensor_range": 2.9},
           "robots": [{"id": 1, "start": [0.0, 0.0], "goal": [7.0, 0.0]},
                      {"id": 2, "start": [3.5, 0.05], "goal": [3.5, 0.05], "max_speed": 0.05,
                       "max_accel": 0.05}]}
    scenario = tuned(manet_sim.load_scenario(doc))  # distress is a `paper` addition
    helped = manet_sim.simulate(scenario).summary
    assert helped["collisions"] == 0 and helped["min_distance_m"] >= 0.3
    assert helped["robots"][0]["arrival_s"] is not None
    import manet_sim.world.planning as planning
    monkeypatch.setattr(planning.RoundPlanner, "_in_distress", lambda self, j, k: False)
    assert manet_sim.simulate(scenario).summary["collisions"] == 1


@pytest.fixture(scope="module")
def sixteen():
    base = manet_sim.load_scenario(PAPER_4.parent / "paper-16-robots.yaml")
    return {a: manet_sim.simulate(dataclasses.replace(base, algorithm=a)).summary
            for a in ("collision-only", "fixed-topology", "adaptive")}


def test_sixteen_robots_adaptive_stays_connected_collision_only_does_not(sixteen):
    a3, a1, a2 = sixteen["adaptive"], sixteen["collision-only"], sixteen["fixed-topology"]
    assert a3["feasible"] and a3["comm_failure_pct"] == 0.0 and a3["collisions"] == 0
    assert a1["comm_failure_pct"] >= 40.0
    assert not a2["feasible"] and a2["travel_time_s"] is None
    # held by their first access robots, the robots that cannot arrive keep the
    # links they have (a stalled access robot held by its own range constraint
    # takes no detour away from its children)
    assert a2["comm_failure_pct"] == 0.0


@pytest.mark.xfail(strict=True, reason="issue 13's target is missed: adaptive takes about 1.2 "
                   "times collision-only's travel time here (docs/results.md)")
def test_sixteen_robots_adaptive_within_1_10_of_collision_only(sixteen):
    # the paper has 1.08; issue 13 asks for at most 1.10
    assert sixteen["adaptive"]["travel_time_s"] <= 1.10 * sixteen["collision-only"]["travel_time_s"]


def test_the_courtesy_option_bends_the_leaders_path_and_keeps_scenario_1_safe():
    # robot 1, the leader, ranks first and by Algorithm 3 ignores everyone;
    # with courtesy it gives way a little to robot 2, which it crosses
    base = tuned(manet_sim.load_scenario(PAPER_4))  # courtesy is a `paper` addition

    def leader_offset(weight):
        planner = dataclasses.replace(base.planner, courtesy_weight=weight)
        result = manet_sim.simulate(dataclasses.replace(base, planner=planner))
        pos = result.trace.pos[:, result.trace.ids.index(1)]
        start, goal = np.array([0.0, 0.0]), np.array([8.0, 2.0])
        line = (goal - start) / np.linalg.norm(goal - start)
        rel = pos - start
        return np.abs(rel[:, 0] * line[1] - rel[:, 1] * line[0]).max(), result.summary

    plain, _ = leader_offset(0.0)
    kind, summary = leader_offset(10.0)
    assert plain < 0.005 and kind > 0.015  # m off its straight line: about 0 and 0.023
    assert summary["feasible"] and summary["collisions"] == 0


# --- who plans first, when beacons are lost ----------------------------------------


@given(st.integers(0, 3), st.integers(0, 3), st.integers(0, 5), st.integers(0, 5),
       st.booleans(), st.booleans())
def test_two_robots_never_both_plan_first(layer_a, layer_b, nb_a, nb_b, a_heard_b, b_heard_a):
    from manet_sim.core.ordering import plans_before
    ra, rb = Rank.of(1, layer_a, nb_a), Rank.of(2, layer_b, nb_b)
    a_first = not plans_before(ra, rb if a_heard_b else None)
    b_first = not plans_before(rb, ra if b_heard_a else None)
    assert not (a_first and b_first)


def _first_pairs(scenario, naive=False, monkeypatch=None):
    """(round, robot, other) for every time a robot judged it plans before a
    neighbour in range, over a whole run."""
    import manet_sim.world.safe_planning as sp
    seen = set()
    original = sp.SafeRoundPlanner._plans_before_me

    def spy(self, j):
        if naive:  # the latest announcement heard, whatever its beacon number
            info = self.agent.neighbours.get(self.team[j].id)
            before = info is not None and info.layer is not None and \
                Rank.of(self.team[j].id, info.layer, info.neighbours) < \
                Rank.of(self.agent.id, *self.agent.announced)
        else:
            before = original(self, j)
        if not before:
            seen.add((self.round_k, self.agent.index, j))
        return before
    monkeypatch.setattr(sp.SafeRoundPlanner, "_plans_before_me", spy)
    manet_sim.simulate(scenario)
    monkeypatch.undo()
    return seen


def test_under_beacon_loss_two_robots_never_both_plan_first(monkeypatch):
    """With 30 % loss robots hold different, stale announcements of each
    other. Ranking on the latest announcement heard lets two robots both
    plan first; ranking on the same beacon number never does."""
    base = manet_sim.load_scenario(PAPER_4.parent / "paper-16-robots.yaml")
    lossy = dataclasses.replace(base, radio=dataclasses.replace(base.radio, loss=0.3),
                                time=dataclasses.replace(base.time, t_max=8.0))

    def both_first(seen):
        return {(k, a, b) for k, a, b in seen if (k, b, a) in seen}

    assert both_first(_first_pairs(lossy, naive=True, monkeypatch=monkeypatch))
    assert not both_first(_first_pairs(lossy, monkeypatch=monkeypatch))
