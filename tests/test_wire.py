"""Live mode's wire format (core/wire.py, docs/wire.md): every message type
comes back as it went, bit for bit, and anything else is refused."""

import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from manet_sim.core import wire
from manet_sim.core.messages import Beacon, Plan
from manet_sim.core.routing import Sync
from manet_sim.core.trajectory import Trajectory

IDS = (1, 2, "scout", 7, "r-5")
INDEX = {rid: i for i, rid in enumerate(IDS)}
robot = st.sampled_from(IDS)
i32 = st.integers(-2 ** 31, 2 ** 31 - 1)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def trajectories(draw):
    m = draw(st.integers(1, 12))
    steps = draw(st.lists(st.floats(1e-3, 10.0), min_size=m, max_size=m))
    t0 = draw(st.floats(-100.0, 1e4))
    breaks = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    if not np.all(np.diff(breaks) > 0):
        breaks = t0 + np.arange(m + 1, dtype=float)
    coefs = np.array(draw(st.lists(finite, min_size=8 * m, max_size=8 * m))).reshape(m, 4, 2)
    return Trajectory(breaks, coefs)


beacons = st.builds(Beacon, robot, i32, st.none() | st.integers(0, 32767),
                    st.integers(0, 65535), st.none() | st.tuples(finite, finite),
                    st.none() | st.lists(robot, max_size=len(IDS)).map(tuple))
syncs = st.builds(Sync, i32, i32, i32, robot, i32, robot)
plans = st.builds(Plan, robot, i32, trajectories(), st.booleans(), st.none() | robot,
                  st.none() | st.lists(robot, max_size=len(IDS)).map(tuple), st.booleans(),
                  st.booleans(), st.booleans(), st.none() | st.tuples(finite, finite),
                  st.booleans())


def same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, Plan):
        ta, tb = a.trajectory, b.trajectory
        return ((a.robot, a.round, a.distress, a.near, a.holds, a.stalled, a.relayed,
                 a.revised, a.goal, a.walled) ==
                (b.robot, b.round, b.distress, b.near, b.holds, b.stalled, b.relayed, b.revised,
                 b.goal, b.walled)
                and np.array_equal(ta.breaks, tb.breaks) and np.array_equal(ta.coefs, tb.coefs))
    return a == b


@given(st.one_of(beacons, syncs, plans), st.integers(0, len(IDS) - 1), finite)
def test_every_message_type_comes_back_bit_for_bit(message, sender, t_send):
    data = wire.encode(message, sender, t_send, INDEX)
    head, back = wire.decode(data, IDS)
    assert same(back, message)
    assert (head.sender, head.t_send, head.delay) == (sender, t_send, 0.0)
    relayed = wire.with_delay(data, 0.0125)
    head2, back2 = wire.decode(relayed, IDS)
    assert same(back2, message) and head2.delay == np.float32(0.0125)


@given(st.one_of(beacons, syncs, plans), st.data())
def test_a_truncated_or_padded_datagram_is_refused(message, data):
    raw = wire.encode(message, 0, 1.5, INDEX)
    cut = data.draw(st.integers(0, len(raw) - 1))
    with pytest.raises(wire.WireError):
        wire.decode(raw[:cut], IDS)
    with pytest.raises(wire.WireError):
        wire.decode(raw + b"\0", IDS)


@given(st.binary(max_size=200))
def test_garbage_is_refused_and_never_raises_anything_else(blob):
    try:
        wire.decode(blob, IDS)
    except wire.WireError:
        pass


def test_wrong_magic_version_type_and_team_are_refused():
    good = wire.encode(Beacon(2, 3, 1, 4, (0.5, -1.0)), 1, 0.25, INDEX)
    head = list(wire.HEADER.unpack_from(good))
    for field, value in ((0, b"XX"), (1, wire.VERSION + 1), (2, 9), (4, len(IDS))):
        bad = head.copy()
        bad[field] = value
        with pytest.raises(wire.WireError):
            wire.decode(wire.HEADER.pack(*bad) + good[wire.HEADER.size:], IDS)
    # a robot index in the payload outside the team
    payload = struct.pack("!HihHBddh", 99, 3, 1, 4, 1, 0.5, -1.0, -1)
    with pytest.raises(wire.WireError):
        wire.decode(wire.HEADER.pack(*head[:3], len(payload), *head[4:]) + payload, IDS)


def test_a_plan_too_large_for_one_datagram_is_refused_when_sent():
    m = 200
    traj = Trajectory(np.arange(m + 1, dtype=float), np.zeros((m, 4, 2)))
    with pytest.raises(wire.WireError):
        wire.encode(Plan(1, 0, traj), 0, 0.0, INDEX)


# 16 says a goal follows the trajectory: set on a PLAN without one, the payload is short
@pytest.mark.parametrize("flags, refused", [(0, False), (1, False), (2, False), (5, False),
                                            (8, False), (15, False), (16, True), (32, False),
                                            (47, False), (64, True), (128, True)])
def test_a_plan_with_an_undefined_flag_bit_is_refused(flags, refused):
    traj = Trajectory(np.array([0.0, 1.0]), np.zeros((1, 4, 2)))
    good = bytearray(wire.encode(Plan(2, 5, traj), 1, 0.25, INDEX))
    good[wire.HEADER.size + 6] = flags  # after robot u16 and round i32
    if refused:
        with pytest.raises(wire.WireError):
            wire.decode(bytes(good), IDS)
    else:
        back = wire.decode(bytes(good), IDS)[1]
        assert (back.distress, back.stalled, back.relayed, back.revised, back.walled) == (
            bool(flags & 1), bool(flags & 2), bool(flags & 4), bool(flags & 8), bool(flags & 32))


def test_a_plan_carries_its_goal_and_a_non_finite_goal_is_refused():
    traj = Trajectory(np.array([0.0, 1.0]), np.zeros((1, 4, 2)))
    data = wire.encode(Plan(2, 5, traj, goal=(3.25, -1.5)), 1, 0.25, INDEX)
    assert len(data) == len(wire.encode(Plan(2, 5, traj), 1, 0.25, INDEX)) + 16
    assert wire.decode(data, IDS)[1].goal == (3.25, -1.5)
    bad = data[:-8] + struct.pack("!d", float("nan"))
    with pytest.raises(wire.WireError):
        wire.decode(bad, IDS)
