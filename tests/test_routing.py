"""Routing (paper §4, Algorithms 1–2): the pure state machine, Example 1
message by message over the radio, loop-freedom and layers by property
tests, leader failure, recovery and change."""

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from manet_sim import load_scenario
from manet_sim.checks import (
    access_forest_problems,
    chain_layer_problems,
    unit_disk_graph,
)
from manet_sim.core.motion import direct_trajectory
from manet_sim.core.routing import Router, Sync
from manet_sim.trace import NO_ACCESS
from manet_sim.world import run_world

# --- the pure state machine ----------------------------------------------------


def test_pure_router_reproduces_example_1():
    order = (0, 1, 2, 3)
    r = {i: Router(i, order, leader=0, Ts=1.0) for i in order}
    # Fig. 2: one update done, layers 0,1,2,1, access -,0,1,0
    assert r[0].leader_tick(0, 0.0) == [Sync(0, 1, 0, 0, 1, 0)]
    r[1].on_sync(Sync(0, 1, 0, 0, 1, 0), 0.0)
    r[3].on_sync(Sync(0, 1, 0, 0, 1, 0), 0.0)
    r[2].on_sync(Sync(0, 1, 0, 0, 2, 1), 0.0)
    assert [(r[i].layer, r[i].access) for i in order] == [(0, None), (1, 0), (2, 1), (1, 0)]
    # t = Ts, the robots stand in a chain 0-1-2-3
    step1 = r[0].leader_tick(1, 1.0)
    assert [(m.update, m.layer, m.sender) for m in step1] == [(2, 1, 0)]
    step2 = r[1].on_sync(step1[0], 1.0)
    assert [(m.update, m.layer, m.sender) for m in step2] == [(2, 2, 1)]
    assert r[0].on_sync(step2[0], 1.0) == ()        # A0 ignores
    step3 = r[2].on_sync(step2[0], 1.0)
    assert [(m.update, m.layer, m.sender) for m in step3] == [(2, 3, 2)]
    assert r[1].on_sync(step3[0], 1.0) == ()        # A1 ignores
    step4 = r[3].on_sync(step3[0], 1.0)
    assert [(m.update, m.layer, m.sender) for m in step4] == [(2, 4, 3)]
    assert r[2].on_sync(step4[0], 1.0) == ()        # A2 ignores
    assert [(r[i].layer, r[i].access, r[i].update) for i in order] == \
        [(0, None, 2), (1, 0, 2), (2, 1, 2), (3, 2, 2)]  # Fig. 3


def test_stale_copies_are_never_adopted():
    r = Router(1, (0, 1, 2), leader=0, Ts=1.0)
    r.on_sync(Sync(0, 5, 0, 0, 2, 2), 5.0)
    assert r.on_sync(Sync(0, 4, 0, 0, 1, 0), 5.1) == ()  # older, though shorter
    assert (r.layer, r.access, r.update) == (2, 2, 5)


def test_timer_disconnects_then_succession_elects():
    order = ("a", "b", "c")
    b = Router("b", order, leader="a", Ts=1.0, timeout=1.5, election=2.0)
    b.on_sync(Sync(0, 3, 0, "a", 1, "a"), 3.0)
    assert b.deadline == 4.5
    assert b.on_deadline(4.5) == () and (b.layer, b.access, b.connected) == (3, None, False)
    assert b.deadline == 5.0
    out = b.on_deadline(5.0, peers_heard=1)  # b is the first successor of a
    assert b.is_leader and out == [Sync(0, 4, 1, "b", 1, "b")]
    c = Router("c", order, leader="a", Ts=1.0, timeout=1.5, election=2.0)
    c.on_sync(Sync(0, 3, 0, "a", 2, "b"), 3.0)
    c.on_deadline(4.5)
    assert c.on_deadline(5.0) == () and not c.is_leader  # b's turn, not c's
    c.on_sync(out[0], 5.0)
    assert (c.leader, c.layer, c.access) == ("b", 1, "b")
    # the designated leader's next round outranks b: b steps down
    assert b.on_sync(Sync(0, 6, 0, "a", 1, "a"), 6.0) != [] and not b.is_leader


def test_a_recovered_designated_leader_keeps_leading_when_a_successor_is_heard_first():
    a = Router("a", ("a", "b"), leader="a", Ts=1.0)
    a.leader_tick(2, 2.0)  # update 3, then a is down while b leads
    assert a.on_sync(Sync(0, 7, 1, "b", 1, "b"), 7.2) == ()  # b's round, heard first
    assert a.is_leader and a.layer == 0
    assert a.leader_tick(7, 8.0) == [Sync(0, 8, 0, "a", 1, "a")]
    # a newer term (a scheduled leader change) is still adopted
    assert a.on_sync(Sync(1, 9, 0, "b", 1, "b"), 9.0) != () and not a.is_leader


def test_recovery_hands_back_even_when_the_successor_ticks_first():
    """b's clock runs 0.2 s ahead, so after a recovers at 5.2 it hears b's
    round (5.3) before its own tick (5.5); it must lead again all the same."""
    scenario = squad([{"t": 2.2, "fail": "a"}, {"t": 5.2, "recover": "a"}])
    import dataclasses
    robots = list(scenario.robots)
    robots[1] = dataclasses.replace(robots[1], params=dataclasses.replace(
        robots[1].params, clock_offset=0.2))
    trace = run_world(dataclasses.replace(scenario, robots=tuple(robots)))
    assert layers_at(trace, 5.4)[2] == 1  # b leads until a's tick
    assert layers_at(trace, 6.1) == ([0, 1, 2, 3], [-1, 0, 1, 2], 0)
    assert layers_at(trace, 8.9)[2] == 0


def test_a_robot_alone_never_elects_itself():
    b = Router("b", ("a", "b"), leader="a", Ts=1.0)
    b.on_sync(Sync(0, 1, 0, "a", 1, "a"), 1.0)
    b.on_deadline(2.5)
    assert b.on_deadline(3.0, peers_heard=0) == () and not b.is_leader


def test_leader_change_opens_a_new_term():
    a = Router("a", ("a", "b"), leader="a", Ts=1.0)
    b = Router("b", ("a", "b"), leader="a", Ts=1.0)
    b.on_sync(a.leader_tick(3, 3.0)[0], 3.0)
    out = b.become_leader(3.5)
    assert out[0].term == 1 and b.is_leader
    a.on_sync(out[0], 3.5)
    assert not a.is_leader and (a.leader, a.access, a.layer) == ("b", "b", 1)
    assert a.on_sync(Sync(0, 9, 0, "a", 1, "a"), 4.0) == ()  # an old term never wins


# --- Example 1 over the simulated radio -------------------------------------------


EXAMPLE_1 = {
    "name": "example-1", "leader": 0, "algorithm": "direct",
    "time": {"t_max": 12.0, "Ts": 10.0, "Tc": 0.5, "Tp": 2.0, "beacon_period": 100.0,
             "linger": 5.0},
    "radio": {"delay": {"model": "constant", "value": 0.002}},
    "robots": [
        {"id": 0, "start": [0.0, 0.0], "goal": [0.0, 0.0]},
        {"id": 1, "start": [2.5, 0.0], "goal": [2.5, 0.0]},
        {"id": 2, "start": [5.0, 0.0], "goal": [5.0, 0.0]},
        # next to robot 0 at the first rounds, at the end of the chain by t = Ts
        {"id": 3, "start": [0.0, -2.5], "goal": [7.5, 0.0]},
    ],
}


def test_example_1_message_by_message():
    states = []
    trace = run_world(load_scenario(EXAMPLE_1),
                      probe=lambda t, table: states.append(
                          (t, table.layer.tolist(), table.access.tolist())))
    before = [s for s in states if s[0] < 9.0][-1]
    assert before[1:] == ([0, 1, 2, 1], [NO_ACCESS, 0, 1, 0])  # Fig. 2
    log = trace.messages
    syncs = [(t, src, (m.update, m.layer, m.sender)) for _, t, src, m in log.broadcasts()
             if m.KIND == "SYNC" and 9.0 < t < 11.0]
    assert [(src, p) for _, src, p in syncs] == [(0, (2, 1, 0)), (1, (2, 2, 1)), (2, (2, 3, 2)),
                                                 (3, (2, 4, 3))]
    assert [round(t, 6) for t, _, _ in syncs] == [10.0, 10.002, 10.004, 10.006]
    # who heard each copy: the chain neighbours only
    heard = {(m.sender, dst) for m_id, _, _, _, src, dst, _ in log.rows()
             for m in [log.payloads[m_id]] if m.KIND == "SYNC" and m.update == 2}
    assert heard == {(0, 1), (1, 0), (1, 2), (2, 1), (2, 3), (3, 2)}
    changes = [s for s in states if 9.0 < s[0] < 11.0]
    # the leader's tick, then one adoption each by 1, 2, 3; the ignored copies change nothing
    assert len(changes) == 4
    assert changes[-1][1:] == ([0, 1, 2, 3], [NO_ACCESS, 0, 1, 2])  # Fig. 3


# --- properties over random layouts, motions, delays and losses -------------------


def team(draw, n, box):
    """n robots with starts and goals pairwise at least 0.4 m apart."""
    pts = st.tuples(st.floats(-box, box), st.floats(-box, box))
    starts = draw(st.lists(pts, min_size=n, max_size=n))
    goals = draw(st.lists(pts, min_size=n, max_size=n))
    for group in (starts, goals):
        a = np.array(group)
        d = np.hypot(*(a[:, None] - a[None]).transpose(2, 0, 1))
        assume(np.all(d[np.triu_indices(n, 1)] >= 0.4))
    return starts, goals


@st.composite
def random_missions(draw):
    n = draw(st.integers(2, 7))
    starts, goals = team(draw, n, box=4.0)
    delay = draw(st.sampled_from([
        {"model": "constant", "value": 0.003},
        {"model": "uniform", "low": 0.0, "high": 0.3},
        {"model": "distance", "base": 0.001, "per_meter": 0.05},
    ]))
    return {
        "name": "prop", "leader": 0, "algorithm": "direct", "seed": draw(st.integers(0, 1000)),
        "time": {"t_max": 6.0, "Ts": draw(st.sampled_from([0.2, 0.5])), "Tc": 0.2, "Tp": 1.0},
        "radio": {"delay": delay, "loss": draw(st.sampled_from([0.0, 0.2, 0.5]))},
        "robot_defaults": {"comm_range": draw(st.sampled_from([1.5, 3.0]))},
        "robots": [{"id": i, "start": list(s), "goal": list(g)}
                   for i, (s, g) in enumerate(zip(starts, goals))],
    }


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(doc=random_missions())
def test_access_graph_is_loop_free_and_chains_consistent_at_every_instant(doc):
    scenario = load_scenario(doc)
    problems, adoptions = [], []
    last = {}

    def probe(t, table):
        leader = table.acting_leader()
        for msg in access_forest_problems(table.access, table.layer, leader):
            problems.append((t, msg))
        for msg in chain_layer_problems(table.access, table.layer, table.stamp, leader):
            problems.append((t, msg))
        for i, (a, u) in enumerate(zip(table.access.tolist(), map(tuple, table.stamp.tolist()))):
            if a != NO_ACCESS and last.get(i) != (a, u):
                adoptions.append((t, i, a))
            last[i] = (a, u)

    trace = run_world(scenario, probe=probe)
    assert problems == []
    # every adopted access robot was in range when the SYNC it came by was sent
    trajs = [direct_trajectory(r.start, r.goal, 1.0, 1.0) for r in scenario.robots]
    sent = {}
    for m_id, t_send, t_deliver, kind, src, dst, lost in trace.messages.rows():
        if kind == "SYNC" and dst is not None and not lost:
            sent.setdefault((t_deliver, src, dst), t_send)
            assert t_deliver >= t_send
    rng = scenario.robots[0].params.comm_range
    for t, i, a in adoptions:
        t_send = sent[(t, a, i)]
        gap = trajs[i].state(t_send)[0] - trajs[a].state(t_send)[0]
        assert np.hypot(*gap) <= rng + 1e-9


def stay_near(r: Router):
    """The robot a router's planner stays near: its access robot while
    connected, else its last access robot (``planner.last_access``, and
    with ``last_access_unlinked`` whatever that robot's own state)."""
    if r.is_leader:
        return None
    return r.access if r.connected else r.last_access


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 8), seed=st.integers(0, 10_000), loss=st.sampled_from([0.1, 0.3, 0.6]))
def test_robots_that_stay_near_their_last_access_robot_never_form_a_ring(n, seed, loss):
    # A lost SYNC leaves whole subtrees disconnected at once; each of their
    # robots then stays near its last access robot, disconnected or not
    # (world/planning._last_access). A ring of such robots would hold one
    # another for good: the pointers must form a forest at every instant,
    # under loss, random delays, moving links and leader successions.
    rng = np.random.default_rng(seed)
    order = tuple(range(n))
    routers = [Router(i, order, leader=0, Ts=1.0) for i in order]
    for r in routers[1:]:
        r.start(0.0)
    pending = []  # (arrival, sequence, receiver, message)
    seq = 0
    links = rng.random((n, n)) < 0.6
    for t in np.arange(0.0, 40.0, 0.05):
        t = float(t)
        if rng.random() < 0.05:  # the links change now and then
            links = rng.random((n, n)) < 0.6
        out = []
        if abs(t - round(t)) < 1e-9:
            for r in routers:
                out += [(r.me, m) for m in r.leader_tick(int(round(t)), t)]
        for r in routers:
            out += [(r.me, m) for m in r.on_deadline(t)]
        due = sorted(p for p in pending if p[0] <= t)
        pending = [p for p in pending if p[0] > t]
        for _, _, dst, msg in due:
            out += [(dst, m) for m in routers[dst].on_sync(msg, t)]
        for src, msg in out:
            for dst in range(n):
                if dst != src and (links[src, dst] or links[dst, src]) and rng.random() >= loss:
                    seq += 1
                    pending.append((t + float(rng.uniform(0.001, 0.3)), seq, dst, msg))
        near = nx.DiGraph()
        near.add_nodes_from(order)
        near.add_edges_from((r.me, stay_near(r)) for r in routers if stay_near(r) is not None)
        assert nx.is_directed_acyclic_graph(near), (t, list(near.edges))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(n=st.integers(2, 12), seed=st.integers(0, 10_000))
def test_static_connected_team_with_equal_delays_has_bfs_layers(n, seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-3, 3, size=(n, 2))
    d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    assume(np.all(d[np.triu_indices(n, 1)] >= 0.4))
    doc = {"name": "static", "leader": int(rng.integers(n)), "algorithm": "direct",
           "time": {"t_max": 2.0, "Ts": 0.5, "Tc": 0.5, "Tp": 2.0},
           "robot_defaults": {"comm_range": 2.0},
           "robots": [{"id": i, "start": p.tolist(), "goal": p.tolist()} for i, p in enumerate(pts)]}
    scenario = load_scenario(doc)
    trace = run_world(scenario)
    g = unit_disk_graph(trace, 0)
    assume(nx.is_connected(g))
    bfs = nx.single_source_shortest_path_length(g, scenario.leader_index)
    for k in range(len(trace.t)):
        assert trace.layer[k].tolist() == [bfs[i] for i in range(n)]


# --- leader failure, recovery and change ----------------------------------------------


def squad(events):
    return load_scenario({
        "name": "squad", "leader": "a", "algorithm": "direct",
        "time": {"t_max": 9.0, "Ts": 0.5, "Tc": 0.5, "Tp": 2.0, "linger": 60.0},
        "robots": [{"id": rid, "start": [x, 0.0], "goal": [x, 0.0]}
                   for rid, x in zip("abcd", (0.0, 2.0, 4.0, 6.0))],
        "events": events,
    })


def layers_at(trace, t):
    k = int(np.argmin(abs(trace.t - t)))
    return trace.layer[k].tolist(), trace.access[k].tolist(), int(trace.leader[k])


def test_leader_failure_elects_the_next_robot_and_recovery_hands_back():
    trace = run_world(squad([{"t": 2.2, "fail": "a"}, {"t": 5.2, "recover": "a"}]))
    n = 4
    # a's last round was at t = 2.0; b, its successor, takes over 2 rounds
    # (Ts = 0.5) after adopting it, at 3.002, and floods at once
    assert layers_at(trace, 2.9) == ([n, n, n, n], [-1, -1, -1, -1], 0)  # a is down
    assert layers_at(trace, 3.05)[2] == 1
    assert layers_at(trace, 3.05)[0][1:] == [0, 1, 2]
    k_recovered = np.flatnonzero((trace.t > 2.2) & np.all(trace.layer[:, 1:] < n, axis=1))[0]
    assert trace.t[k_recovered] <= 2.2 + 2 * 0.5  # within two rounds of the failure
    # a recovers at 5.2 and leads again from its next round (5.5)
    assert layers_at(trace, 5.4)[2] == 1
    assert layers_at(trace, 5.6) == ([0, 1, 2, 3], [-1, 0, 1, 2], 0)


def test_scheduled_leader_change_reroutes_within_a_round():
    trace = run_world(squad([{"t": 4.1, "leader_change": "d"}]))
    assert layers_at(trace, 4.05) == ([0, 1, 2, 3], [-1, 0, 1, 2], 0)
    assert layers_at(trace, 4.15) == ([3, 2, 1, 0], [1, 2, 3, -1], 3)
    assert layers_at(trace, 8.0) == ([3, 2, 1, 0], [1, 2, 3, -1], 3)


def test_failed_robot_neither_sends_nor_receives():
    trace = run_world(squad([{"t": 1.0, "fail": "c"}]))
    c = 2
    for m_id, t_send, t_deliver, kind, src, dst, lost in trace.messages.rows():
        if t_send >= 1.0:
            assert src != c
        if t_deliver is not None and t_deliver > 1.0 and dst == c:
            pytest.fail("a failed robot was handed a message")  # pragma: no cover
    # d is cut off behind the dead relay: disconnected (layer N) from 1.0 + timeout
    assert layers_at(trace, 3.0)[0] == [0, 1, 4, 4]


def test_each_robot_ticks_on_its_own_clock():
    # The leader's clock runs 0.1 s ahead and 0.1 % fast: its k-th routing
    # tick falls at sim time (k * Ts - 0.1) / 1.001. Robot b's beacons come
    # half a beacon period after its own (unskewed) ticks.
    doc = {"name": "clocks", "leader": "a", "algorithm": "direct",
           "time": {"t_max": 3.0, "Ts": 0.5, "Tc": 0.5, "Tp": 2.0, "linger": 60.0},
           "robots": [{"id": "a", "start": [0.0, 0.0], "goal": [0.0, 0.0],
                       "clock_offset": 0.1, "clock_drift": 1e-3},
                      {"id": "b", "start": [2.0, 0.0], "goal": [2.0, 0.0]}]}
    trace = run_world(load_scenario(doc))
    ticks = [t for _, t, src, m in trace.messages.broadcasts() if m.KIND == "SYNC" and src == 0]
    expected = [(k * 0.5 - 0.1) / 1.001 for k in range(0, 7)]
    assert np.allclose(ticks, expected, atol=1e-12)
    beacons = [t for _, t, src, m in trace.messages.broadcasts() if m.KIND == "BEACON" and src == 1]
    assert np.allclose(beacons, [(k + 0.5) * 0.5 for k in range(-1, 6)], atol=1e-12)
