"""The radio medium: range at send time, delay, loss, per-link FIFO."""

from dataclasses import dataclass

import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from manet_sim.core.motion import direct_trajectory
from manet_sim.scenario.model import (
    BurstLoss,
    ConstantDelay,
    DistanceDelay,
    ExponentialJitter,
    UniformDelay,
    UniformJitter,
)
from manet_sim.trace import MessageLog
from manet_sim.world.kinematics import Kinematics
from manet_sim.world.radio import Radio


@dataclass(frozen=True)
class Ping:
    KIND = "PING"
    src: int
    seq: int


def build(starts, goals, ranges, delay, loss, seed=0, burst=None, jitter=None):
    env = simpy.Environment()
    kin = Kinematics(env, len(starts))
    trajs = [direct_trajectory(s, g, 1.0, 1.0) for s, g in zip(starts, goals)]
    for i, tr in enumerate(trajs):
        kin.follow(i, tr)
    log = MessageLog()
    radio = Radio(env, kin, np.asarray(ranges, float), delay, loss, seed, log, burst=burst,
                  jitter=jitter)
    got = []
    for j in range(len(starts)):
        radio.attach(j, {Ping: lambda m, j=j: got.append((env.now, j, m))})
    return env, radio, trajs, log, got


def send_at(env, radio, schedule):
    """schedule: list of (time, sender); each send carries a running seq."""
    def proc():
        for seq, (t, s) in enumerate(sorted(schedule)):
            yield env.timeout(max(0.0, t - env.now))  # equal times: no negative rounding
            radio.broadcast(s, Ping(s, seq))
    env.process(proc())


points = st.tuples(st.floats(-6, 6), st.floats(-6, 6))
delays = st.one_of(
    st.builds(ConstantDelay, st.floats(0.0, 0.05)),
    st.tuples(st.floats(0.0, 0.05), st.floats(0.0, 0.05)).map(lambda lh: UniformDelay(min(lh), max(lh))),
    st.builds(DistanceDelay, st.floats(0.0, 0.01), st.floats(0.0, 0.01)),
)


@settings(max_examples=60, deadline=None)
@given(layout=st.lists(st.tuples(points, points, st.floats(1.0, 5.0)), min_size=2, max_size=10),
       delay=delays, loss=st.sampled_from([0.0, 0.3]),
       schedule=st.lists(st.tuples(st.floats(0.0, 8.0), st.integers(0, 9)), min_size=1, max_size=40),
       seed=st.integers(0, 2**32))
def test_deliveries_are_in_range_after_their_delay_and_complete(layout, delay, loss, schedule, seed):
    n = len(layout)
    starts = [s for s, _, _ in layout]
    goals = [g for _, g, _ in layout]
    ranges = [r for _, _, r in layout]
    schedule = [(t, s % n) for t, s in schedule]
    env, radio, trajs, log, got = build(starts, goals, ranges, delay, loss, seed)
    send_at(env, radio, schedule)
    env.run(until=20.0)

    sends = {}
    for m, t_send, t_deliver, kind, src, dst, lost in log.rows():
        sends.setdefault(m, (t_send, src))
        if dst is None:
            continue
        assert dst != src
        p_s, p_d = trajs[src].state(t_send)[0], trajs[dst].state(t_send)[0]
        assert np.hypot(*(p_s - p_d)) <= min(ranges[src], ranges[dst]) + 1e-9
    expected = sorted((t_d, dst, m) for m, _, t_d, _, _, dst, lost in log.rows()
                      if dst is not None and not lost)
    seen = sorted((t, j, msg.seq) for t, j, msg in got)
    assert seen == expected  # every kept receiver hears each message exactly once, on time
    for t, j, msg in got:
        t_send, src = sends[msg.seq]
        assert msg.src == src != j
        assert t >= t_send


@settings(max_examples=40, deadline=None)
@given(value=st.floats(0.0, 0.2), times=st.lists(st.floats(0.0, 3.0), min_size=2, max_size=30))
def test_equal_delay_messages_on_a_link_arrive_in_send_order(value, times):
    env, radio, _, _, got = build([(0, 0), (1, 0)], [(0, 0), (1, 0)], [3, 3], ConstantDelay(value), 0.0)
    send_at(env, radio, [(t, 0) for t in times])
    env.run()
    seqs = [m.seq for _, j, m in got if j == 1]
    assert seqs == sorted(seqs) and len(seqs) == len(times)


def test_out_of_range_robots_hear_nothing():
    env, radio, _, log, got = build([(0, 0), (2.9, 0), (3.1, 0)], [(0, 0), (2.9, 0), (3.1, 0)],
                                    [3, 3, 3], ConstantDelay(0.01), 0.0)
    send_at(env, radio, [(0.0, 0)])
    env.run()
    assert [(j, round(t, 9)) for t, j, _ in got] == [(1, 0.01)]


def test_range_is_the_smaller_of_the_two():
    env, radio, _, _, got = build([(0, 0), (2.0, 0)], [(0, 0), (2.0, 0)], [3.0, 1.5], ConstantDelay(0.0), 0.0)
    send_at(env, radio, [(0.0, 0), (0.1, 1)])
    env.run()
    assert got == []


def test_range_is_checked_at_send_time_not_delivery_time():
    # Robot 1 drives away from robot 0 at up to 1 m/s; a 2 s delay lets it
    # leave range before delivery, and the message still arrives.
    env, radio, _, _, got = build([(0, 0), (2.5, 0)], [(0, 0), (9, 0)], [3, 3], ConstantDelay(2.0), 0.0)
    send_at(env, radio, [(0.5, 0), (3.0, 0)])
    env.run()
    assert [(j, m.seq) for _, j, m in got] == [(1, 0)]


def test_loss_rate_is_within_binomial_bounds():
    n_msgs, p = 20_000, 0.3
    env, radio, _, log, got = build([(0, 0), (1, 0)], [(0, 0), (1, 0)], [3, 3], ConstantDelay(0.001), p, seed=7)
    send_at(env, radio, [(k * 0.01, 0) for k in range(n_msgs)])
    env.run()
    lost = n_msgs - len(got)
    sigma = (n_msgs * p * (1 - p)) ** 0.5
    assert abs(lost - n_msgs * p) < 4 * sigma
    assert log.counts(1e9)["PING"] == {"sent": n_msgs, "delivered": len(got), "lost": lost, "in_flight": 0}


def test_uniform_delays_cover_their_interval_and_streams_are_seeded():
    def delays(seed):
        env, radio, _, _, got = build([(0, 0), (1, 0)], [(0, 0), (1, 0)], [3, 3],
                                      UniformDelay(0.01, 0.02), 0.0, seed=seed)
        send_at(env, radio, [(k * 0.1, 0) for k in range(500)])
        env.run()
        return np.array(sorted(t for t, _, _ in got)) - np.arange(500) * 0.1
    a, b = delays(1), delays(1)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, delays(2))
    assert a.min() >= 0.01 - 1e-12 and a.max() <= 0.02 + 1e-12
    assert a.min() < 0.011 and a.max() > 0.019


# --- faults: burst loss and jitter ------------------------------------------------


def link_losses(burst, loss=0.0, n_msgs=20_000, seed=7, jitter=None):
    """Loss of each message on the link 0 -> 1, in send order."""
    env, radio, _, log, _ = build([(0, 0), (1, 0)], [(0, 0), (1, 0)], [3, 3],
                                  ConstantDelay(0.001), loss, seed=seed, burst=burst,
                                  jitter=jitter)
    send_at(env, radio, [(k * 0.01, 0) for k in range(n_msgs)])
    env.run()
    return np.array([lost for *_, lost in log.rows()]), log


def test_burst_loss_has_its_stationary_rate_and_comes_in_bursts():
    burst = BurstLoss(p_bad=0.02, p_good=0.2, loss_bad=1.0, loss_good=0.0)
    lost, _ = link_losses(burst)
    assert burst.mean_loss == pytest.approx(0.02 / 0.22)
    assert abs(lost.mean() - burst.mean_loss) < 0.02
    # after a loss the next message is lost with probability 1 - p_good
    after = lost[1:][lost[:-1]]
    assert abs(after.mean() - 0.8) < 0.03
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0])))[::2]
    assert abs(runs.mean() - 1 / 0.2) < 0.6  # mean burst length 1 / p_good


def test_bernoulli_loss_stays_independent():
    lost, _ = link_losses(None, loss=0.3)
    after = lost[1:][lost[:-1]]
    assert abs(after.mean() - 0.3) < 0.03


def test_burst_loss_is_kept_per_link():
    burst = BurstLoss(p_bad=0.05, p_good=0.2)
    env, radio, _, log, _ = build([(0, 0), (1, 0), (2, 0)], [(0, 0), (1, 0), (2, 0)], [3] * 3,
                                  ConstantDelay(0.001), 0.0, seed=3, burst=burst)
    send_at(env, radio, [(k * 0.01, 0) for k in range(5000)])
    env.run()
    rows = list(log.rows())
    to1 = np.array([lost for *_, dst, lost in rows if dst == 1])
    to2 = np.array([lost for *_, dst, lost in rows if dst == 2])
    assert to1.any() and to2.any() and not np.array_equal(to1, to2)


def test_jitter_adds_its_delay_and_draws_from_its_own_stream():
    uniform = UniformJitter(max=0.01)
    env, radio, _, log, got = build([(0, 0), (1, 0)], [(0, 0), (1, 0)], [3, 3],
                                    ConstantDelay(0.002), 0.0, seed=4, jitter=uniform)
    send_at(env, radio, [(k * 0.1, 0) for k in range(2000)])
    env.run()
    delays = np.array([t_deliver - t_send for _, t_send, t_deliver, *_ in log.rows()])
    assert delays.min() >= 0.002 - 1e-12 and delays.max() <= 0.012 + 1e-12
    assert abs(delays.mean() - 0.007) < 0.0005
    expo = ExponentialJitter(mean=0.004)
    lost_plain, _ = link_losses(BurstLoss(p_bad=0.05), loss=0.1, n_msgs=3000)
    lost_jitter, log = link_losses(BurstLoss(p_bad=0.05), loss=0.1, n_msgs=3000, jitter=expo)
    assert np.array_equal(lost_plain, lost_jitter)  # jitter does not disturb the loss draws
    d = np.array([t_deliver - t_send for _, t_send, t_deliver, *_ in log.rows()]) - 0.001
    assert abs(d.mean() - 0.004) < 0.0005


def test_jitter_can_reorder_messages_on_a_link():
    env, radio, _, _, got = build([(0, 0), (1, 0)], [(0, 0), (1, 0)], [3, 3],
                                  ConstantDelay(0.001), 0.0, seed=2,
                                  jitter=UniformJitter(max=0.01))
    send_at(env, radio, [(k * 0.001, 0) for k in range(200)])
    env.run()
    seqs = [m.seq for _, j, m in got]
    assert sorted(seqs) == list(range(200)) and seqs != sorted(seqs)
