"""The direct mover: time-optimal rest-to-rest straight lines."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from manet_sim.core.motion import direct_trajectory, direct_travel_time
from manet_sim.core.trajectory import Trajectory


def test_long_move_accelerates_cruises_and_brakes():
    tr = direct_trajectory((0, 0), (8, 2), 1.0, 1.0)
    d = math.hypot(8, 2)
    assert tr.t_end == pytest.approx(d + 1.0)  # D/u + u/a
    assert direct_travel_time(d, 1.0, 1.0) == pytest.approx(tr.t_end)
    p, v, a = tr.state(0.5 * tr.t_end)
    assert np.hypot(*v) == pytest.approx(1.0) and np.hypot(*a) == 0.0
    assert np.array_equal(tr.state(tr.t_end)[0], [8.0, 2.0])


def test_short_move_is_a_triangle():
    tr = direct_trajectory((0, 0), (0.5, 0), 1.0, 1.0)
    assert tr.t_end == pytest.approx(2 * math.sqrt(0.5))
    _, v, _ = tr.state(math.sqrt(0.5))
    assert v[0] == pytest.approx(math.sqrt(0.5))


def test_no_move_rests():
    tr = direct_trajectory((1, 1), (1, 1), 1.0, 1.0)
    p, v, a = tr.state(3.0)
    assert p.tolist() == [1, 1] and v.tolist() == [0, 0]


@settings(max_examples=80, deadline=None)
@given(start=st.tuples(st.floats(-20, 20), st.floats(-20, 20)),
       goal=st.tuples(st.floats(-20, 20), st.floats(-20, 20)),
       u=st.floats(0.1, 3.0), a=st.floats(0.1, 3.0))
def test_limits_hold_densely_and_motion_is_continuous(start, goal, u, a):
    tr = direct_trajectory(start, goal, u, a)
    ts = np.linspace(tr.t_start, tr.t_end + 1.0, 2001)
    p, v, acc = tr.sample(ts)
    assert np.all(np.hypot(*v.T) <= u * (1 + 1e-9))
    assert np.all(np.hypot(*acc.T) <= a * (1 + 1e-9))
    assert np.allclose(p[0], start) and np.allclose(p[-1], goal, atol=1e-9)
    for b in tr.breaks[1:-1]:  # position and velocity continuous at every break
        left = tr.sample(np.array([b - 1e-9]))
        right = tr.sample(np.array([b]))
        assert np.allclose(left[0], right[0], atol=1e-6) and np.allclose(left[1], right[1], atol=1e-6)
    dist = math.hypot(goal[0] - start[0], goal[1] - start[1])
    if dist > 0:
        assert tr.t_end - tr.t_start == pytest.approx(direct_travel_time(dist, u, a), abs=1e-9)


def test_sample_and_state_agree():
    tr = direct_trajectory((0, 0), (3, 4), 1.2, 0.7)
    ts = np.linspace(-1, 9, 57)
    P, V, A = tr.sample(ts)
    for k, t in enumerate(ts):
        p, v, a = tr.state(t) if t >= tr.t_start else tr.state(tr.t_start)
        if t >= tr.t_start:
            assert np.allclose(P[k], p) and np.allclose(V[k], v) and np.allclose(A[k], a)


def test_positions_and_velocities_are_the_bits_of_sample():
    # the hot paths ask for one part alone; it must be sample's, bit for bit,
    # before the start (resting at the first point), on every piece and after the end
    tr = direct_trajectory((0.3, -1.1), (3, 4), 1.2, 0.7, t0=0.4)
    ts = np.concatenate([np.linspace(-1, 9, 57), tr.breaks, [tr.t_start - 1e-12, tr.t_end]])
    p, v, _ = tr.sample(ts)
    assert np.array_equal(tr.positions(ts), p) and np.array_equal(tr.velocities(ts), v)
    assert np.array_equal(tr.positions(ts[:3]), [tr.coefs[0, 0]] * 3)  # before it starts
    assert not tr.velocities(ts).any(axis=1)[ts >= tr.t_end].any()    # at rest after it ends


def test_trajectory_rejects_bad_breaks():
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory(np.array([0.0, 0.0]), np.zeros((1, 4, 2)))
    with pytest.raises(ValueError, match="shape"):
        Trajectory(np.array([0.0, 1.0]), np.zeros((2, 4, 2)))


def test_braking_from_a_crawl_too_slow_to_register_is_a_rest():
    from manet_sim.core.motion import braking_trajectory

    tr = braking_trajectory((1.0, 2.0), (1e-17, 0.0), 1.0, 1234.5)
    assert np.array_equal(tr.state(1300.0)[0], [1.0, 2.0])
    tr = braking_trajectory((0.0, 0.0), (0.6, 0.8), 0.5, 3.0)  # 1 m/s, stops after 2 s
    p, v, a = tr.state(4.0)
    assert tr.t_end == pytest.approx(5.0) and np.allclose(v, [0.3, 0.4])
    assert np.allclose(tr.state(6.0)[0], [0.6, 0.8])  # 1 m along the heading


def test_position_is_the_position_of_state_bit_for_bit():
    # before the start, on every piece, at each break and after the end
    rng = np.random.default_rng(0)
    for _ in range(200):
        m = int(rng.integers(1, 9))
        traj = Trajectory(np.cumsum(rng.uniform(0.1, 1.0, m + 1)) - 1.0,
                          rng.normal(size=(m, 4, 2)))
        for t in np.concatenate([rng.uniform(-2.0, 10.0, 5), traj.breaks]):
            p = traj.state(float(t))[0]
            assert traj.position(float(t)) == (p[0], p[1])
