"""The safe planner's pure parts, without SimPy: the plan as a QP
(core.corridor), the separating lines (core.separation) and one round's
decision (core.safe_round)."""

import dataclasses

import numpy as np
import pytest

from manet_sim.core.corridor import SIDES, Problem, solve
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


@pytest.mark.parametrize("knots", [4, 8])
def test_a_turning_plan_and_its_bernstein_points_keep_within_the_leash(knots):
    # the length bounded is that of p0, b1, P2..P_m (core.corridor): the
    # curve from any moment on, and every Bernstein point, stay within it
    from manet_sim.core.bezier import mul, piece_map
    rng = np.random.default_rng(11)
    bound = 0
    for _ in range(30):
        heading = rng.uniform(0, 2 * np.pi)
        v0 = rng.uniform(0.3, 1.0) * np.array([np.cos(heading), np.sin(heading)])
        goal = rng.uniform(-6, 6, 2)
        pb = Problem(0.0, np.zeros(2), v0, np.zeros(2), goal, 2.0, knots, 1.0, 1.0, R,
                     leash=1.1)
        sol = solve(pb)
        assert sol.ok
        traj = sol.trajectory
        p = dense(traj, 0.0, 2.0)[0]
        step = np.hypot(*np.diff(p, axis=0).T)
        rest = step[::-1].cumsum()[::-1]  # the length still to go from each sample
        assert rest.max() <= 1.1 + 1e-6
        points = np.vstack([mul(piece_map(0.0, b - a), c)
                            for a, b, c in zip(traj.breaks[:-1], traj.breaks[1:], traj.coefs)])
        assert np.hypot(*points.T).max() <= 1.1 + 1e-6
        bound += rest.max() > 1.0  # the leash binds in many of these
    assert bound >= 5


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


def test_committed_trajectories_that_cross_give_way_to_lines_between_their_braking():
    # outside the model (loss): two committed trajectories that run into each
    # other head-on. No line separates them; keeping them is a collision. Both
    # robots draw the same lines between the two braking trajectories from t0
    # instead, and both plans keep clear of each other and of the other's braking
    from manet_sim.core.motion import braking_trajectory
    a = direct_trajectory([0.0, 0.0], [3.0, 0.0], 1.0, 1.0, t0=0.0)
    b = direct_trajectory([3.6, 0.05], [0.6, 0.05], 1.0, 1.0, t0=0.0)
    t0 = 0.75
    assert gap(a, b, t0, t0 + 6.0) < 2 * R

    def inputs(me, own, other, goal):
        nb = Neighbour(1 - me, R, 3.0, other, other, 0, True)
        return RoundInputs(me, 1, t0, own, np.asarray(goal), R, 1.0, 1.0, (nb,), (), CONFIG)

    da = decide(inputs(0, a, b, [3.0, 0.0]))
    db = decide(inputs(1, b, a, [0.6, 0.05]))
    assert da.status == "ok" and db.status == "ok"
    assert da.avoided == (1,) and db.avoided == (0,)
    brake_a = braking_trajectory(*a.state(t0)[:2], 1.0, t0)
    brake_b = braking_trajectory(*b.state(t0)[:2], 1.0, t0)
    assert gap(da.trajectory, db.trajectory, t0, t0 + 6.0) >= 2 * R
    assert gap(da.trajectory, brake_b, t0, t0 + 6.0) >= 2 * R
    assert gap(brake_a, db.trajectory, t0, t0 + 6.0) >= 2 * R
    # when the braking trajectories come too close as well, both keep theirs
    late = 1.9  # 0.8 m apart, closing at 2 m/s: each brakes 0.5 m
    assert decide(dataclasses.replace(inputs(0, a, b, [3.0, 0.0]), t_commit=late)).status \
        == "blocked"


def test_a_robot_squeezed_against_braking_lines_breaks_them_least_and_keeps_every_other_line():
    # a and b run into each other (as above) while c follows a closely: the
    # line with c holds a on, the braking lines with b hold it back, and no
    # plan satisfies both. Keeping a's trajectory would hit b's for sure; the
    # round takes the plan that breaks the braking lines least, with c's
    # line kept hard, and says by how much (slack)
    from manet_sim.core.motion import braking_trajectory
    a = direct_trajectory([0.0, 0.0], [1.0, 0.0], 1.0, 1.0, t0=0.0)
    b = direct_trajectory([1.8, 0.05], [0.2, 0.05], 1.0, 1.0, t0=0.0)
    c = direct_trajectory([-0.34, 0.0], [0.66, 0.0], 1.0, 1.0, t0=0.0)
    t0 = 0.5
    assert gap(a, b, t0, t0 + 6.0) < 2 * R
    nb_b, nb_c = (Neighbour(j, R, 3.0, traj, traj, 0, True) for j, traj in ((1, b), (2, c)))

    def round_with(*neighbours):
        return decide(RoundInputs(0, 1, t0, a, np.array([1.0, 0.0]), R, 1.0, 1.0, neighbours,
                                  (), CONFIG))

    assert round_with(nb_b).status == "ok"
    d = round_with(nb_b, nb_c)
    assert d.status == "braking" and d.avoided == (1, 2) and d.slack > 0.0
    assert d.trajectory is not a
    assert gap(d.trajectory, c, t0, t0 + 6.0) >= 2 * R
    brake_b = braking_trajectory(*b.state(t0)[:2], 1.0, t0)
    # b's part of the braking lines keeps it threshold / 2 away; a's plan
    # breaks its part by at most the slack
    assert gap(d.trajectory, brake_b, t0, t0 + 6.0) >= 2 * R + CONFIG.margin - d.slack
    assert gap(d.trajectory, b, t0, t0 + 6.0) > gap(a, b, t0, t0 + 6.0)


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


def test_a_robot_taken_for_crashed_on_a_relay_is_kept_clear_of_only_where_its_plan_reaches():
    # silent for two rounds, last seen resting 3.5 m away: unheard, it may
    # have gone anywhere within u_max per round since, so the robot keeps its
    # trajectory; relayed as crashed, it is exactly on that plan, out of reach
    own = resting([0.0, 0.0], 0.0)
    there = resting([3.5, 0.0], 0.0)
    for relayed, status in ((False, "blocked"), (True, "ok")):
        nb = Neighbour(1, R, 3.0, None, there, 1, True, relayed_silent=relayed)
        d = decide(RoundInputs(0, 4, 2.25, own, np.array([0.0, 5.0]), R, 1.0, 1.0, (nb,), (),
                               CONFIG))
        assert d.status == status, relayed
    # but one that its plan can reach is kept clear of all the same
    near = Neighbour(1, R, 3.0, None, resting([1.0, 0.0], 0.0), 1, True, relayed_silent=True)
    d = decide(RoundInputs(0, 4, 2.25, own, np.array([5.0, 0.0]), R, 1.0, 1.0, (near,), (),
                           CONFIG))
    assert d.status == "blocked" and d.trajectory is own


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


def test_the_batched_hull_point_has_the_bits_of_the_one_at_a_time_one():
    from manet_sim.core.bezier import closest_many, closest_to_origin
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(3000, 4, 2)) * rng.uniform(0.01, 3.0, (3000, 1, 1))
    pts += rng.normal(size=(3000, 1, 2))
    pts[:100, 1] = pts[:100, 0]              # a repeated point
    pts[100:200] = pts[100:200, :1]          # all four the same
    pts[200:300, :, 1] = 2 * pts[200:300, :, 0]  # on a line through the origin
    one_by_one = np.array([closest_to_origin(p) for p in pts])
    assert np.array_equal(closest_many(pts), one_by_one)
    assert np.any(np.all(one_by_one == 0.0, axis=1))  # some hulls hold the origin


def test_lines_from_a_later_moment_are_the_tail_of_the_lines_bit_for_bit():
    # two robots of a pair start their rounds at different moments: the lines
    # they share must not depend on that beyond which intervals are skipped
    a, b = crossing_pair()
    full = canonical(0, 1, a, b, R, R, 0.0, 1e-3)
    for later in (1.2, 2.6, 4.5):
        tail = canonical(0, 1, a, b, R, R, 0.0, 1e-3, needed_from=later)
        kept = [ln for ln in full if ln.t1 > later]
        assert 0 < len(tail) == len(kept) < len(full)
        for x, y in zip(tail, kept):
            assert (x.t0, x.t1) == (y.t0, y.t1)
            assert np.array_equal(x.normal, y.normal) and np.array_equal(x.split, y.split)


def test_lines_worked_out_in_one_batch_have_the_bits_of_lines_worked_out_alone():
    # a robot works out its lines against all its neighbours at once
    # (separation.prefetch); its neighbour may work out the same pair alone,
    # and the two must agree bit for bit
    from manet_sim.core.separation import _lines, _lines_many
    rng = np.random.default_rng(5)
    trajs = [direct_trajectory(rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), 1.0, 1.0,
                               t0=float(rng.uniform(0, 2))) for _ in range(12)]
    trajs += [resting([0.0, 0.0], 0.5), resting([0.2, 0.0], 0.0)]  # these two overlap
    a, b = crossing_pair()
    requests = [(a, b, R, R, 0.0, 1e-3, -np.inf, 0.0), (a, b, R, 0.2, 0.0, 1e-3, 2.6, 0.4),
                (trajs[-2], trajs[-1], R, R, 0.5, 1e-3, 1.0, 0.4)]
    requests += [(trajs[i], trajs[j], R, 0.1, max(trajs[i].t_start, trajs[j].t_start), 1e-3,
                  float(rng.uniform(0, 3)), float(rng.choice([0.0, 0.25, 0.5])))
                 for i, j in rng.integers(0, 12, (20, 2)) if i != j]
    together = _lines_many(requests)  # a's lines, and b's: the same turned over
    alone = [_lines(*rq) for rq in requests]
    assert together[2] is None and alone[2] is None  # the overlapping pair: no line
    assert sum(found is not None for found in alone) > 10
    for x, y in zip(together, alone):
        assert (x is None) == (y is None)
        if x is not None:
            for side, sign in ((x[0], 1.0), (x[1], -1.0)):
                assert [(ln.t0, ln.t1) for ln in side] == [(ln.t0, ln.t1) for ln in y]
                assert all(np.array_equal(p.normal, sign * q.normal)
                           and np.array_equal(p.split, sign * q.split) for p, q in zip(side, y))


def _slack_at_rest(line, traj, r, t):
    c = np.polyval(line.split[::-1], t - line.t0)
    return float(traj.position(t) @ line.normal - c - r)


def test_the_robot_behind_gets_the_follow_share_of_a_line_and_each_keeps_half_the_threshold():
    # a leads along +x, b follows 0.6 m behind it; c comes the other way
    a = direct_trajectory([0.6, 0.0], [2.6, 0.0], 1.0, 1.0, t0=0.0)
    b = direct_trajectory([0.0, 0.0], [1.8, 0.0], 1.0, 1.0, t0=0.0)
    c = direct_trajectory([4.0, 0.05], [3.2, 0.05], 1.0, 1.0, t0=0.0)
    T = 1e-3
    for share in (0.0, 0.25, 0.5):
        lead, follow = a, b
        for i, j in ((0, 1), (1, 0)):  # the leader with the lower index, then the higher
            me_ahead = canonical(i, j, lead, follow, R, R, 0.0, T, share=share)
            me_behind = canonical(j, i, follow, lead, R, R, 0.0, T, share=share)
            rest = max(lead.t_end, follow.t_end) + 1.0
            ahead_slack = _slack_at_rest(me_ahead[-1], lead, R, rest)
            behind_slack = _slack_at_rest(me_behind[-1], follow, R, rest)
            slack = ahead_slack + behind_slack  # the gap beyond R + R at rest
            assert slack == pytest.approx(0.8 - 2 * R)
            # the robot behind gets T/2 plus (0.5 + share) of what is beyond T
            assert behind_slack == pytest.approx(T / 2 + (0.5 + share) * (slack - T))
            for lines, traj in ((me_ahead, lead), (me_behind, follow)):  # committed: own side
                for ln in lines:
                    ts = np.linspace(ln.t0, min(ln.t1, rest), 30)
                    assert min(_slack_at_rest(ln, traj, R, t) for t in ts) >= T / 2 - 1e-12
    # closing in head-on, neither follows: the line halves the slack
    ab = canonical(0, 1, a, c, R, R, 0.0, T, share=0.5)
    ba = canonical(1, 0, c, a, R, R, 0.0, T, share=0.5)
    rest = 5.0
    assert _slack_at_rest(ab[-1], a, R, rest) == pytest.approx(_slack_at_rest(ba[-1], c, R, rest))


def test_a_robot_in_file_closes_up_by_the_follow_share_and_the_pair_stays_apart():
    # b follows a along +x; both committed plans rest 0.45 m apart (0.15 m of
    # slack); both replan at t0 for goals far ahead
    a = direct_trajectory([1.3, 0.0], [2.0, 0.0], 1.0, 1.0, t0=0.0)
    b = direct_trajectory([0.8, 0.0], [1.55, 0.0], 1.0, 1.0, t0=0.0)
    t0 = 0.5
    ends = {}
    for share in (0.0, 0.4):
        config = dataclasses.replace(CONFIG, follow_share=share, right_hand=0.0)
        db = decide(RoundInputs(1, 1, t0, b, np.array([4.0, 0.0]), R, 1.0, 1.0,
                                (Neighbour(0, R, 3.0, a, a, 0, True, before_me=False),), (),
                                config))
        da = decide(RoundInputs(0, 1, t0, a, np.array([4.0, 0.0]), R, 1.0, 1.0,
                                (Neighbour(1, R, 3.0, b, b, 0, True, before_me=True),), (),
                                config))
        assert da.status == "ok" and db.status == "ok"
        for x, y in ((da.trajectory, db.trajectory), (da.trajectory, b), (a, db.trajectory)):
            assert gap(x, y, t0, t0 + 6.0) >= 2 * R
        ends[share] = db.trajectory.end_position[0]
    # at rest b may come up to its part of the slack, less the margin
    slack = 0.45 - 2 * R
    assert ends[0.0] == pytest.approx(1.55 + 0.5 * slack - 1e-3, abs=1e-4)
    assert ends[0.4] == pytest.approx(1.55 + 0.5e-3 + 0.9 * (slack - 1e-3) - 1e-3, abs=1e-4)


def test_rows_added_as_they_are_broken_reach_the_optimum_of_all_rows(monkeypatch):
    from manet_sim.core import corridor
    seen = []
    real = corridor._qp

    def keep(H, f, A, b, start, group):
        seen.append((H, f, A, b, start, group))
        return real(H, f, A, b, start, group)

    monkeypatch.setattr(corridor, "_qp", keep)
    # committed: a plan towards (4, 0), and a robot crossing in front of it
    a = solve(Problem(0.0, np.array([-2.0, 0.0]), np.zeros(2), np.zeros(2), np.array([4.0, 0.0]),
                      2.0, 8, 1.0, 1.0, R, leash=1.1)).trajectory
    b = direct_trajectory([-1.0, -1.0], [-1.0, 1.5], 1.0, 1.0, t0=0.0)
    lines = (tuple(canonical(0, 1, a, b, R, R, 0.0, 1e-3, needed_from=0.5)),)
    for goal in ([4.0, 0.0], [0.5, 3.0], [-3.0, -2.0], [1.0, -0.2]):
        for near in ((), ((b, 3.0),), ((b, 0.05),)):
            pb = Problem(0.5, *a.state(0.5), np.asarray(goal), 2.0, 8, 1.0, 1.0, R, leash=1.1,
                         lines=lines, near=near)
            solve(pb)
    lazy = [real(*s) for s in seen]
    whole = [real(H, f, A, b, np.ones(len(b), bool), g) for H, f, A, b, _, g in seen]
    assert sum(z is not None for z, *_ in whole) >= 8
    assert any(z is None for z, *_ in whole)  # and some are infeasible
    parts = 0
    for (z1, v1, *_), (z2, v2, *_), s in zip(lazy, whole, seen):
        assert (z1 is None) == (z2 is None)
        if z1 is not None:
            assert abs(v1 - v2) <= 1e-7 * max(1.0, abs(v2))
            assert np.abs(z1 - z2).max() <= 1e-6
        parts += s[4].sum() < len(s[3])  # the first working set was a part
    # the range polygons' sides wait until broken: of the 8 problems with a
    # robot to stay near, most leave some out of the first working set (the
    # leash implies every side in the others)
    assert parts >= 6


def test_options_after_one_whose_range_rows_do_not_bind_cannot_do_better():
    from manet_sim.core.corridor import solve_each
    from manet_sim.core.safe_round import RELAY_GAIN
    rng = np.random.default_rng(7)
    skipped = 0
    for _ in range(40):
        goal = rng.uniform(-4, 4, 2)
        others = [direct_trajectory(rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), 1.0, 1.0, t0=0.0)
                  for _ in range(3)]
        options = [((traj, float(rng.uniform(1.0, 4.0))),) for traj in others]
        pb = Problem(0.0, np.zeros(2), np.zeros(2), np.zeros(2), goal, 2.0, 4, 1.0, 1.0, R,
                     leash=1.1)
        every, early = solve_each(pb, options), solve_each(pb, options, until_free=True)
        assert len(early) <= len(every)
        skipped += len(every) - len(early)
        for a, b in zip(early, every):  # the options solved are solved the same
            assert a.ok == b.ok and (not a.ok or np.array_equal(a.trajectory.coefs,
                                                                 b.trajectory.coefs))
        free = [i for i, sol in enumerate(early) if sol.ok and not sol.near_binds]
        if free:  # no option left unsolved would have won by more than a tie
            best = early[free[0]].cost
            assert all(sol.cost >= best - 1e-9 for sol in every if sol.ok)
            assert not any(sol.ok and sol.cost < best - RELAY_GAIN for sol in every[free[0]:])
    assert skipped > 0


def test_a_robot_keeps_more_room_inside_the_reach_of_a_moving_robot_than_a_resting_one():
    # the goal lies far beyond reach: the plan presses on the range polygon
    def farthest(near):
        pb = Problem(0.0, np.array([0.5, 0.0]), np.zeros(2), np.zeros(2), np.array([9.0, 0.0]),
                     2.0, 8, 1.0, 1.0, R, leash=1.1, near=((near, 1.0),))
        sol = solve(pb)
        assert sol.ok
        t = np.linspace(0.0, 6.0, 601)
        return float(np.hypot(*(sol.trajectory.sample(t)[0] - near.sample(t)[0]).T).max())
    resting_gap = farthest(resting([0.0, 0.0], 0.0))
    moving_gap = farthest(direct_trajectory([0.0, 0.0], [0.3, 0.0], 1.0, 1.0, 0.0))
    assert 1.0 - 0.02 - 0.03 <= resting_gap <= 1.0 - 0.02 + 1e-6
    assert moving_gap <= 1.0 - 0.1 + 1e-6 < resting_gap


def test_the_identity_memo_answers_only_for_the_very_same_trajectories():
    from manet_sim.core.memo import IdentityMemo
    memo = IdentityMemo(size=2)
    a, b = crossing_pair()
    twin = type(a)(a.breaks.copy(), a.coefs.copy())  # equal content, another object
    calls = []

    def compute(tag):
        calls.append(tag)
        return tag

    assert memo.get((a,), (1.0,), lambda: compute("a")) == "a"
    assert memo.get((a,), (1.0,), lambda: compute("again")) == "a"   # remembered
    assert memo.get((twin,), (1.0,), lambda: compute("twin")) == "twin"
    assert memo.get((a,), (2.0,), lambda: compute("a2")) == "a2"     # another key
    assert memo.get((a,), (1.0,), lambda: compute("a1")) == "a1"     # the oldest went
    assert calls == ["a", "twin", "a2", "a1"]


def test_an_arrived_robot_may_keep_a_link_near_the_edge_of_reach_but_not_past_it():
    # a robot at its goal, 2.995 m from a resting robot it must stay near
    # (reach 3 m): the rest margin (2 cm) is more than it can make up at once
    # (its acceleration is bounded), so it must give up the link; keep_reach
    # lets it stay, and no plan then takes it closer than 1 mm to the reach
    from manet_sim.core.corridor import KEEP_EDGE
    access = resting([0.0, 0.0], 0.0)
    here = np.array([2.995, 0.0])
    for goal in (here, here + [0.03, 0.01]):  # at its goal, or within 5 cm of one further out
        base = Problem(0.0, here, np.zeros(2), np.zeros(2), goal, 2.0, 8, 1.0, 1.0, R,
                       leash=1.1, near=((access, 3.0),))
        assert not solve(base).ok
        kept = solve(dataclasses.replace(base, keep_reach=True))
        assert kept.ok
        d = np.hypot(*dense(kept.trajectory, 0.0, 4.0)[0].T)
        assert d.max() <= 3.0 - KEEP_EDGE + 1e-9
        if goal is here:  # at its goal it stays there
            assert np.abs(d - 2.995).max() < 1e-3
    # closer to the edge than 1 mm it is not held there (nor pushed in): as without
    edge = Problem(0.0, np.array([2.9995, 0.0]), np.zeros(2), np.zeros(2), np.array([2.9995, 0.0]),
                   2.0, 8, 1.0, 1.0, R, leash=1.1, near=((access, 3.0),), keep_reach=True)
    assert not solve(edge).ok
    # near a robot that moves it may not: the 0.1 m margin stands
    moving = direct_trajectory([0.0, 0.0], [0.2, 0.0], 1.0, 1.0, t0=0.0)
    pb = Problem(0.0, here, np.zeros(2), np.zeros(2), here, 2.0, 8, 1.0, 1.0, R, leash=1.1,
                 near=((moving, 3.0),), keep_reach=True)
    assert not solve(pb).ok


LANE_CONFIG = dataclasses.replace(CONFIG, lane=1.6)


def crowd(count: int, with_goals: bool = True):
    """Robot 0 at (-1.5, 0) bound for (1.5, 0), and ``count`` of the three
    others of a circle swap of four at rest: every straight run crosses the
    centre at the same time."""
    places = [(0.0, -1.5), (1.5, 0.0), (0.0, 1.5)][:count]
    return tuple(Neighbour(i + 1, R, 3.0, resting(p, 0.0), resting(p, 0.0), 0, True,
                           goal=-np.array(p) if with_goals else None)
                 for i, p in enumerate(places))


def lane_round(neighbours, config=LANE_CONFIG, lane=0.0):
    start = np.array([-1.5, 0.0])
    return decide(RoundInputs(0, 1, 0.25, resting(start, 0.0), np.array([1.5, 0.0]), R, 1.0,
                              1.0, neighbours, (), config, start, lane))


def test_a_robot_whose_way_meets_three_others_keeps_right_along_a_lane():
    d = lane_round(crowd(3))
    straight = lane_round(crowd(3), config=CONFIG)  # lane off
    assert d.status == "ok" and d.lane == pytest.approx(1.6 / 4 * 3)
    assert straight.lane == 0.0
    end, end_straight = d.trajectory.end_position, straight.trajectory.end_position
    assert abs(end_straight[1]) < 1e-6  # by symmetry, straight on
    assert end[1] < -0.05 and end[0] > -1.3  # to the right of +x, and on along its way


def test_two_meetings_or_neighbours_that_do_not_say_their_goal_leave_the_way_straight():
    straight = lane_round(crowd(3), config=CONFIG).trajectory
    for neighbours in (crowd(2), crowd(3, with_goals=False)):
        d = lane_round(neighbours)
        assert d.lane == 0.0
        assert np.array_equal(d.trajectory.coefs, lane_round(neighbours, config=CONFIG)
                              .trajectory.coefs)
    assert abs(straight.end_position[1]) < 1e-6


def test_a_lane_once_taken_is_kept_when_the_meetings_are_over():
    d = lane_round(crowd(3, with_goals=False), lane=0.8)
    assert d.lane == 0.8 and d.trajectory.end_position[1] < -0.02


def test_line_rows_the_leash_implies_are_left_out_and_change_no_plan(monkeypatch):
    # a robot on its way with neighbours near and far: the far ones' lines
    # give rows that no plan within the leash can break (docs/safety.md)
    from manet_sim.core import corridor
    rng = np.random.default_rng(11)
    own = solve(Problem(0.0, np.zeros(2), np.zeros(2), np.zeros(2), np.array([4.0, 0.0]), 2.0, 8,
                        1.0, 1.0, R, leash=1.1)).trajectory  # committed: ends at rest
    others = [resting([0.8, 0.45], 0.0), direct_trajectory([-1.0, -0.6], [3.0, -0.6], 1.0, 1.0)]
    others += [resting([float(x), 2.8], 0.0) for x in rng.uniform(-1, 3, 3)]
    lines = tuple(canonical(0, i + 1, own, traj, R, R, 0.0, 1e-3, needed_from=0.5)
                  for i, traj in enumerate(others))
    problems = [Problem(0.5, *own.state(0.5), np.asarray(goal, float), 2.0, 8, 1.0, 1.0, R,
                        leash=1.1, lines=lines) for goal in ([4.0, 0.0], [0.0, 3.0], [1.0, -3.0])]
    trimmed = [solve(pb) for pb in problems]
    monkeypatch.setattr(corridor, "_leash_slack", lambda st: np.inf)  # nothing is implied
    whole = [solve(pb) for pb in problems]
    for a, b in zip(trimmed, whole):
        assert a.ok and b.ok
        assert a.rows < b.rows - 50  # the far robots' rows went
        ts = np.linspace(0.5, 2.5, 201)
        assert np.abs(a.trajectory.sample(ts)[0] - b.trajectory.sample(ts)[0]).max() <= 1e-5


def test_a_robot_at_rest_at_its_goal_keeps_its_plan_unsolved_only_while_the_round_would():
    # status rest: the committed trajectory is kept and nothing solved; the
    # round it stands for would have planned to stay there, near the same robot
    from manet_sim.core import safe_round
    from manet_sim.core.safe_round import REST
    goal = np.array([2.0, 0.0])
    cfg = dataclasses.replace(CONFIG, keep_reach=True)

    def round_(committed, access, config=cfg, solve_anyway=False, monkey=None):
        inp = RoundInputs(0, 3, 1.25, committed, goal, R, 1.0, 1.0, (),
                          ((1, access, 3.0),), config)
        if solve_anyway:
            monkey.setattr(safe_round, "_rests", lambda _: (False, None))
        return decide(inp)

    at_goal = resting(goal, 0.0)
    near = resting([0.0, 0.0], 0.0)
    d = round_(at_goal, near)
    assert (d.status, d.solves, d.near) == ("rest", 0, 1) and d.trajectory is at_goal
    with pytest.MonkeyPatch.context() as mp:
        full = round_(at_goal, near, solve_anyway=True, monkey=mp)
    assert full.status == "ok" and full.near == 1 and full.solves >= 1
    assert np.abs(dense(full.trajectory, 1.25, 5.0)[0] - goal).max() < REST
    # 1 cm from its goal it still plans (and creeps there)
    off = resting(goal + [0.01, 0.0], 0.0)
    d = round_(off, near)
    assert d.status == "ok" and d.solves >= 1
    assert np.hypot(*(d.trajectory.end_position - goal)) < 0.01
    # 1 mm from it, it rests, unless goal_tolerance is so tight that 1 mm
    # would be more than a tenth of it: a resting robot has always arrived
    close = resting(goal + [1e-3, 0.0], 0.0)
    assert round_(close, near).status == "rest"
    tight = dataclasses.replace(cfg, goal_tolerance=5e-3)
    d = round_(close, near, config=tight)
    assert d.status == "ok" and np.hypot(*(d.trajectory.end_position - goal)) < 1e-3
    # its access robot sets off out of reach: it plans, and follows
    leaving = direct_trajectory([0.0, 0.0], [-2.0, 0.0], 1.0, 1.0, t0=0.0)
    d = round_(at_goal, leaving)
    assert d.status != "rest" and d.solves >= 1
    assert d.trajectory.end_position[0] < goal[0] - 0.5
    # at 2.995 m of a resting robot only keep_reach lets it stay; without, it plans
    edge = resting([goal[0] - 2.995, 0.0], 0.0)
    assert round_(at_goal, edge).status == "rest"
    d = round_(at_goal, edge, config=dataclasses.replace(cfg, keep_reach=False))
    assert d.status != "rest" and d.solves >= 1


def test_a_search_sweeps_each_way_further_each_time_and_turns_by_whole_polygon_sides():
    from manet_sim.core.corridor import SIDES, _towards
    from manet_sim.core.safe_round import SEARCH_HOLD, search_goal, search_turn
    turns = [search_turn(r) for r in range(400)]
    sweeps = [t for i, t in enumerate(turns) if i == 0 or t != turns[i - 1]]
    assert sweeps[:6] == [1, -1, 2, -2, 3, -3]
    assert turns[:SEARCH_HOLD + 5] == [1] * (SEARCH_HOLD + 4) + [-1]  # held longer further out
    assert turns.count(-2) >= SEARCH_HOLD + 8
    assert max(map(abs, turns)) == SIDES // 2 and sweeps[SIDES] == 1  # half the polygon, then again
    pivot, goal = np.array([1.0, -2.0]), np.array([1.7, 1.4])
    for turn in (1, -1, 3, SIDES // 2):
        aim = search_goal(goal, pivot, turn)
        assert np.hypot(*(aim - pivot)) == pytest.approx(np.hypot(*(goal - pivot)), abs=1e-12)
        # the range polygon turned towards the new aim is the same polygon,
        # so a robot held at its corner stays inside it while it moves on
        old, new = _towards(goal - pivot), _towards(aim - pivot)
        assert np.abs(new @ old.T).max(axis=1) == pytest.approx(np.ones(SIDES), abs=1e-12)
    assert not np.allclose(search_goal(goal, pivot, 1), goal)


def wedge_round(detour: bool, start=(-0.6, 0.0), crashed: bool = False):
    """Robot 0 bound for (1.5, 0), with two robots at rest at (0, +-0.27) on
    its way: the gap between their discs (0.24 m) is narrower than it.
    ``crashed``: both long silent, taken for crashed on their last plans."""
    start = np.array(start)
    neighbours = tuple(Neighbour(i + 1, R, 3.0, None if crashed else resting(p, 0.0),
                                 resting(p, 0.0), -10 if crashed else 0, True)
                       for i, p in enumerate([(0.0, 0.27), (0.0, -0.27)]))
    return decide(RoundInputs(0, 1, 0.25, resting(start, 0.0), np.array([1.5, 0.0]), R, 1.0,
                              1.0, neighbours, (), CONFIG, start, 0.0, detour))


@pytest.mark.parametrize("start, crashed", [((-0.6, 0.0), False), ((-0.31, 0.0), False),
                                            ((-0.6, 0.0), True)])
def test_a_detour_backs_out_of_a_gap_too_narrow_and_goes_round(start, crashed):
    straight, detour = wedge_round(False, start, crashed), wedge_round(True, start, crashed)
    assert straight.status == detour.status == "ok"
    assert len(straight.frozen) == (2 if crashed else 0)
    # straight on, it presses into the gap; on the detour it backs off and
    # turns to pass outside one of the two robots
    assert abs(straight.trajectory.end_position[1]) < 0.1
    assert straight.trajectory.end_position[0] > start[0] - 0.05
    end = detour.trajectory.end_position
    assert abs(end[1]) > 0.3 and end[0] < start[0] - 0.05


def test_a_detour_takes_a_gap_its_margin_closes_when_no_other_way_is_open():
    from manet_sim.core.safe_round import DETOUR_GAP, _detour
    # the goal is walled in by robots at rest on a ring round it: every gap
    # between their discs is closed but one, and that one is wider than the
    # robot by less than the detour's margin on each side
    goal, r = np.array([0.0, 0.0]), 0.1
    wide = 2 * r + 2 * r + 1.2 * DETOUR_GAP  # centres' distance over the one gap
    half = np.arcsin(wide / 2 / 1.0)
    angles = half + np.linspace(0.0, 2 * np.pi - 2 * half, 20)  # the rest closer than 2 (2r)
    assert 2 * np.sin((angles[1] - angles[0]) / 2) < 4 * r
    ring = [resting((np.cos(a), np.sin(a)), 0.0) for a in angles]
    neighbours = tuple(Neighbour(i + 1, r, 3.0, t, t, 0, True) for i, t in enumerate(ring))
    start = np.array([2.0, 1.5])  # off the gap's line: the way bends through it
    inp = RoundInputs(0, 1, 0.25, resting(start, 0.0), goal, r, 1.0, 1.0, neighbours, (),
                      CONFIG, start, 0.0, True)
    way, point = _detour(inp, start, goal, 0.25)
    assert np.allclose(way[0], start) and np.allclose(way[-1], goal)
    # through the one gap, which lies on the ring where it meets the x axis
    crossing = way[np.argmin(np.abs(np.hypot(*way.T) - 1.0))]
    assert abs(crossing[1]) < wide / 2 and crossing[0] > 0
    assert np.hypot(*(point - start)) > 0.5


def test_a_detour_round_a_robot_beside_it_follows_the_bend_at_speed():
    # a robot at rest touches this one's side, between it and its goal: the
    # way bends round it at once. Aiming at the point in sight (not a metre
    # on, behind the robot at rest) slides the plan round along the
    # separating line at full stretch instead of a crawl
    start, at = np.array([0.0, 0.0]), (0.25, 0.18)
    nb = (Neighbour(1, R, 3.0, resting(at, 0.0), resting(at, 0.0), 0, True),)
    d = decide(RoundInputs(0, 1, 0.25, resting(start, 0.0), np.array([1.0, 0.6]), R, 1.0, 1.0,
                           nb, (), CONFIG, start, 0.0, True))
    end = d.trajectory.end_position
    assert d.status == "ok" and end[1] < 0  # round the robot at rest on the shorter side
    assert np.hypot(*end) > 0.5


def test_a_robot_walled_in_by_robots_at_rest_says_so_and_the_one_beside_it_makes_way():
    from manet_sim.core.safe_round import DETOUR_GAP, MAKE_WAY
    r = R
    # robot 0 is walled in: a ring of six robots at rest 2 cm from it and
    # from each other
    ring = [(0.32 * np.cos(a), 0.32 * np.sin(a))
            for a in np.linspace(0.0, 2 * np.pi, 6, endpoint=False)]
    neighbours = tuple(Neighbour(i + 1, r, 3.0, resting(p, 0.0), resting(p, 0.0), 0, True)
                       for i, p in enumerate(ring))
    start = np.zeros(2)
    walled = decide(RoundInputs(0, 1, 0.25, resting(start, 0.0), np.array([3.0, 0.0]), r, 1.0,
                                1.0, neighbours, (), CONFIG, start, 0.0, True))
    assert walled.walled and walled.status == "ok"
    straight = decide(RoundInputs(0, 1, 0.25, resting(start, 0.0), np.array([3.0, 0.0]), r, 1.0,
                                  1.0, neighbours, (), CONFIG, start, 0.0, False))
    assert not straight.walled  # only a detour looks for a way
    # the robot of the ring on its way, at rest at its own goal: it rests,
    # unless the robot inside says it is walled in; then it steps straight
    # back from it
    me = np.array(ring[0])
    for flag in (False, True):
        inside = Neighbour(1, r, 3.0, resting(start, 0.0), resting(start, 0.0), 0, True,
                           walled=flag)
        others = tuple(Neighbour(i + 2, r, 3.0, resting(p, 0.0), resting(p, 0.0), 0, True)
                       for i, p in enumerate(ring[1:]))
        d = decide(RoundInputs(0, 1, 0.25, resting(me, 0.0), me, r, 1.0, 1.0, (inside,) + others,
                               (), CONFIG, me, 0.0, False))
        if not flag:
            assert d.status == "rest"
            continue
        assert d.status == "ok"
        end = d.trajectory.end_position
        assert end[0] > me[0] + 0.1 and abs(end[1]) < 0.05  # away from robot 1
        assert np.hypot(*end) <= 2 * r + MAKE_WAY * r + 2 * DETOUR_GAP + 1e-6


def test_a_relaxed_plan_works_its_way_back_into_reach_by_its_end():
    # at rest 1.2 m from a resting robot it must stay within 1 m of, its goal
    # beyond: the plan must stray at its start, and the goal pulls it out
    near = resting([0.0, 0.0], 0.0)

    def plan(fade):
        pb = Problem(0.0, np.array([1.2, 0.0]), np.zeros(2), np.zeros(2), np.array([9.0, 0.0]),
                     2.0, 4, 1.0, 1.0, R, leash=1.1, near=((near, 1.0),), soft_near=True,
                     soft_fade=fade)
        sol = solve(pb)
        assert sol.ok and sol.slack > 0.15
        t = np.linspace(0.0, 2.0, 201)
        gap = np.hypot(*sol.trajectory.sample(t)[0].T)
        assert gap.max() <= 1.2 + 1e-9  # it never strays further than it starts
        return sol, float(np.hypot(*sol.trajectory.end_position))
    bound, inner = 1.0 - Problem.range_margin_rest, np.cos(np.pi / SIDES)
    uniform, uniform_end = plan(1.0)
    faded, faded_end = plan(0.25)
    # one slack everywhere: it stays out there, a round later as far out again
    assert uniform_end > 1.2 - 1e-6
    # the slack fading to a quarter: it plans its way back, to within a
    # quarter of the slack of the reach (the polygon's sides cut the disc)
    assert faded_end <= (bound * inner + 0.25 * faded.slack) / inner + 1e-6
    assert faded_end < bound + 0.1
