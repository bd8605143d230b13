"""The way round robots at rest (core.detour, planner.detour)."""

import numpy as np

from manet_sim.core.detour import along, way_round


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
