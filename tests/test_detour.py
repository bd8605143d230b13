"""The way round robots at rest (core.detour, planner.detour)."""

import numpy as np

from manet_sim.core.detour import along, in_sight, way_round


def _points(way, n=200):
    legs = np.hypot(*np.diff(way, axis=0).T)
    s = np.linspace(0.0, legs.sum(), n)
    return np.array([along(way, x) for x in s])


def _clearance(way, centres, radii):
    p = _points(way)
    return (np.hypot(p[:, None, 0] - centres[None, :, 0], p[:, None, 1] - centres[None, :, 1])
            - radii[None, :]).min()


def test_a_clear_straight_way_is_the_way():
    way = way_round([0, 0], [4, 0], np.array([[2.0, 2.0]]), np.array([0.5]))
    assert np.array_equal(way, [[0, 0], [4, 0]])


def test_the_way_goes_round_a_gap_too_narrow_and_cuts_no_disc():
    centres, radii = np.array([[2.0, 0.45], [2.0, -0.45]]), np.array([0.5, 0.5])
    way = way_round([0, 0], [4, 0], centres, radii)
    assert len(way) > 2 and np.array_equal(way[0], [0, 0]) and np.array_equal(way[-1], [4, 0])
    assert _clearance(way, centres, radii) >= -1e-9
    assert abs(along(way, 2.0)[1]) > 0.9  # round one of the discs, not between them


def test_random_ways_cut_no_disc_and_are_never_shorter_than_the_straight_one():
    rng = np.random.default_rng(7)
    for _ in range(50):
        centres = rng.uniform(0, 4, (6, 2))
        radii = rng.uniform(0.2, 0.5, 6)
        start, goal = np.array([-0.5, 2.0]), np.array([4.5, 2.0])
        way = way_round(start, goal, centres, radii)
        if way is None:
            continue
        assert _clearance(way, centres, radii) >= -1e-9
        assert np.hypot(*np.diff(way, axis=0).T).sum() >= 5.0 - 1e-12


def test_a_robot_touching_a_disc_may_leave_it_but_not_cross_it():
    centres, radii = np.array([[2.0, 0.0]]), np.array([0.6])  # holds the start
    way = way_round([1.5, 0.0], [4.0, 0.0], centres, radii)
    assert len(way) > 2
    # the disc is shrunk to leave the start just outside: the way keeps that far out
    assert _clearance(way, centres, np.array([0.5 - 1e-6])) >= -1e-9


def test_a_goal_walled_in_has_no_way():
    angle = np.linspace(0, 2 * np.pi, 13)[:-1]
    centres = np.stack([4 + np.cos(angle), np.sin(angle)], axis=1)
    assert way_round([0, 0], [4, 0], centres, np.full(12, 0.5)) is None


def _cuts(a, b, centres, radii):
    """Does the straight line from a to b cut one of the discs?"""
    s = np.linspace(0.0, 1.0, 400)[:, None]
    p = np.asarray(a) + s * (np.asarray(b) - np.asarray(a))
    return bool((np.hypot(p[:, None, 0] - centres[None, :, 0], p[:, None, 1] - centres[None, :, 1])
                 < radii[None, :] - 1e-9).any())


def test_the_point_aimed_at_round_a_bend_is_in_sight():
    # a disc just off the straight way: the way bends round it close by, and
    # the point a metre on lies past the bend, behind the disc
    centres, radii = np.array([[0.6, 0.1]]), np.array([0.5])
    start, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    way = way_round(start, goal, centres, radii)
    assert len(way) > 2
    assert _cuts(start, along(way, 1.0), centres, radii)
    point = in_sight(way, 1.0, centres, radii)
    assert not _cuts(start, point, centres, radii)
    on = np.hypot(*(way[1] - start))  # at least the first corner, which is always in sight
    assert np.hypot(*(point - start)) >= on - 1e-9
    assert min(np.hypot(*(point - q)) for q in _points(way, 2000)) < 1e-2  # on the way
    # a straight way is in sight all along
    straight = way_round(start, goal, np.array([[1.5, 2.0]]), np.array([0.5]))
    assert np.allclose(in_sight(straight, 1.0, centres[:0], radii[:0]), [1.0, 0.0])


def test_a_robot_short_of_a_gap_barely_wider_than_it_goes_back_and_round_past_it_goes_on():
    # the robot's centre may pass between the bare discs only within 5 mm of
    # the axis; the grown discs (5 cm more) close the gap and hold the robot
    centres = np.array([[0.0, 0.305], [0.0, -0.305]])
    bare, grown = np.full(2, 0.3), np.full(2, 0.35)
    goal = np.array([2.0, 0.0])
    short = way_round(np.array([-0.05, 0.0]), goal, centres, grown, bare)
    assert len(short) > 2 and np.abs(_points(short)[:, 1]).max() > 0.6  # round a disc
    assert _clearance(short, centres, bare) >= -1e-9
    past = way_round(np.array([0.05, 0.0]), goal, centres, grown, bare)
    assert np.array_equal(past, [[0.05, 0.0], goal])
