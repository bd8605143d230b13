"""Handover under `adaptive` with the `safe` planner: which relays a robot
may stay near, and three layouts whose last robot used to wait for ever
(docs/safety.md, Connectivity stalls)."""

from types import SimpleNamespace

import numpy as np
import pytest

import manet_sim
from manet_sim.world.planning import handover_candidates
from manet_sim.world.safe_planning import SafeRoundPlanner


def _agent(layer, relays, positions, goal=(0.0, 0.0)):
    router = SimpleNamespace(layer=layer, known_relays=lambda: dict(relays))
    neighbours = {m: SimpleNamespace(position=p) for m, p in positions.items()}
    return SimpleNamespace(router=router, neighbours=neighbours,
                           spec=SimpleNamespace(goal=goal))


def test_relays_one_layer_deeper_only_fill_the_places_the_others_leave():
    # robots 2 and 3 relay from this robot's layer, 4 and 5 from one deeper;
    # 4 is nearest the goal, but it may only take a place left over
    agent = _agent(1, {2: 1, 3: 1, 4: 2, 5: 2},
                   {2: (3.0, 0.0), 3: (2.0, 0.0), 4: (0.5, 0.0), 5: (1.0, 0.0)})
    index_of = {m: m - 1 for m in range(1, 6)}
    deeper = {4: True, 5: True}.get
    assert handover_candidates(agent, index_of, 2, deeper=deeper) == [2, 1]
    assert handover_candidates(agent, index_of, 3, deeper=deeper) == [2, 1, 3]
    # without the say-so of ``deeper`` (a possible descendant) never
    assert handover_candidates(agent, index_of, 4) == [2, 1]
    assert handover_candidates(agent, index_of, 4, deeper={4: False, 5: True}.get) == [2, 1, 4]


@pytest.mark.parametrize("count, seed", [(6, 3), (12, 2), (12, 6), (12, 4015),
                                          (16, 4001)])
def test_a_layout_whose_last_robot_used_to_wait_for_ever_finishes(count, seed):
    # 6 / 3: robot 5's goal is 3.19 m from the leader and only robot 6, one
    # layer deeper and at rest at its goal, can relay it there. 12 / 2: robot
    # 12 rests 2.995 m from robot 11, inside the 2 cm rest margin, and robot 7
    # needs it as its relay (planner.keep_reach). 12 / 6: robot 6's goal is
    # within reach only of its children 4 and 12; robot 4, at its goal, stays
    # near robot 5 instead once robot 6's PLAN says it is stalled, and so can
    # be robot 6's deeper relay. 12 / 4015: robot 8 rests 2.96 m from robot 4,
    # the relay that reaches its goal, just outside the range polygon that
    # points at that goal (the next test). 16 / 4001: robot 2's goal is 3.06 m
    # from its access robot 5 and within reach only of robot 3, its child at
    # its goal, whose other neighbour, robot 4, is 3's child at its goal too;
    # robot 3 now passes robot 2's stalled flag on, so robot 4 stays near
    # robot 13, robot 3 near robot 4, and robot 2 can take robot 3
    doc = {"name": "handover", "leader": 1, "seed": seed, "algorithm": "adaptive",
           "robot_defaults": {"radius": 0.15}, "time": {"t_max": 40.0},
           "robots": {"generate": "random-swap", "count": count, "spacing": 1.5, "seed": seed}}
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["collisions"] == 0
    assert all(r["arrival_s"] is not None for r in s["robots"]), s["robots"]
    assert s["comm_failure_pct"] <= 1.0  # issue 13's bar for comm failure


def test_a_robot_outside_the_goals_range_polygon_but_in_reach_can_hand_over():
    # the relay rests at the origin; the robot rests 2.96 m from it, its goal
    # 2.85 m from it and 6.7 degrees off: inside the reach, but the polygon
    # with a corner towards the goal reaches only about 2.95 m in the robot's
    # direction, so no plan near the relay could start; the polygon with a
    # corner towards the robot holds both
    from manet_sim.core import corridor
    from manet_sim.core.trajectory import resting

    def polar(r, degrees):
        a = np.radians(degrees)
        return np.array([r * np.cos(a), r * np.sin(a)])
    relay = resting([0.0, 0.0], 0.0)
    pb = corridor.Problem(10.0, polar(2.96, 91.2), np.zeros(2), np.zeros(2), polar(2.854, 97.9),
                          2.0, 8, 1.0, 1.0, 0.15, leash=1.1, near=((relay, 3.0),))
    towards_goal = corridor._towards(pb.goal)
    bound = corridor._reach_bound(3.0, pb.range_margin_rest, None)
    assert (towards_goal @ pb.position).max() > bound  # outside the goal's polygon
    sol = corridor.solve(pb)
    assert sol.ok
    assert np.hypot(*(sol.trajectory.end_position - pb.position)) > 0.1  # on its way
    ends = sol.trajectory.positions(np.linspace(10.0, 12.0, 81))
    assert np.hypot(ends[:, 0], ends[:, 1]).max() <= 3.0 - pb.range_margin_rest + 1e-6


# Robot 5's goal is 3.4 m from robot 2, its access robot, and 2.9 m from
# robot 4, which is the only robot that reaches it; where robot 2's reach
# holds robot 5 nearest its goal, robot 4 is 3.13 m away, just out of radio
# range (docs/safety.md, Connectivity stalls)
EDGE = [{"id": 1, "start": [2.59, -0.27], "goal": [2.59, -0.27]},
        {"id": 2, "start": [0.0, 0.0], "goal": [0.0, 0.0]},
        {"id": 3, "start": [4.3, 1.7], "goal": [4.3, 1.7]},
        {"id": 4, "start": [3.315, 4.34], "goal": [3.315, 4.34]},
        {"id": 5, "start": [-1.2, 1.8], "goal": [0.59, 3.348]}]


@pytest.mark.parametrize("search", [True, False])
def test_a_robot_held_at_the_edge_of_reach_searches_along_it_for_the_relay_it_needs(search):
    doc = {"name": "edge", "leader": 1, "seed": 0, "algorithm": "adaptive",
           "robot_defaults": {"radius": 0.15}, "time": {"t_max": 40.0},
           "planner": {"search": search}, "robots": EDGE}
    result = manet_sim.simulate(manet_sim.load_scenario(doc))
    s = result.summary
    assert s["collisions"] == 0 and s["comm_failure_pct"] == 0.0
    arrival = s["robots"][4]["arrival_s"]
    if search:
        assert arrival is not None  # it found robot 4 and handed over to it
    else:
        end = result.trace.pos[-1][4]
        assert arrival is None and np.hypot(*(end - np.array([3.315, 4.34]))) > 3.0


# random-swap/12, layout 14, under the suite's jitter (radio seed 21): robot
# 9's goal is reachable only through robot 5, at rest at its goal. When robot
# 9 came into range of robot 5, the routing made robot 9 robot 5's access
# robot and robot 5 robot 11's; robot 11 then stayed near robot 5, so robot
# 5, whose access robot 9 was stalled, had no relay to let go of robot 9 for
# (robot 11's plan stayed near it) and stayed near robot 9, its parent, not
# a relay robot 9 could hand over to; robot 9 was still searching at t_max.
# The range polygon turned towards a robot outside the goal's polygon
# (corridor._oriented) lets the robots on the way hand over instead, and so
# does robot 5 passing robot 9's stalled flag on; without both it stalls
TURNED_ROUND = {"name": "turned-round", "leader": 1, "seed": 21, "algorithm": "adaptive",
                "robot_defaults": {"radius": 0.15}, "time": {"t_max": 47.3},
                "radio": {"jitter": {"model": "exponential", "mean": 0.02}},
                "robots": {"generate": "random-swap", "count": 12, "spacing": 1.5, "seed": 14}}


def test_a_robot_whose_relay_stayed_near_it_still_arrives(monkeypatch):
    from manet_sim.core import corridor
    s = manet_sim.simulate(manet_sim.load_scenario(TURNED_ROUND)).summary
    assert s["collisions"] == 0
    assert all(r["arrival_s"] is not None for r in s["robots"]), s["robots"]
    assert s["comm_failure_pct"] < 2.0

    def towards_goal(pb, traj, centre, reach, margin, moves):
        goal = corridor._towards(np.asarray(pb.goal, float) - traj.end_position)
        bound, _ = corridor._polygon(pb, centre, reach, margin, moves, goal,
                                     pb.position - centre[0])
        return goal, bound
    monkeypatch.setattr(corridor, "_oriented", towards_goal)
    # with the goal's polygon alone, robot 5 passing robot 9's stalled flag on
    # to robot 11 closes the stall as well (the layouts of the test above)
    s = manet_sim.simulate(manet_sim.load_scenario(TURNED_ROUND)).summary
    assert s["collisions"] == 0
    assert all(r["arrival_s"] is not None for r in s["robots"]), s["robots"]

    def stalled_not_passed_on(self, access):
        return self._no_progress() and self._gap > self.config.goal_tolerance
    monkeypatch.setattr(SafeRoundPlanner, "_stalled", stalled_not_passed_on)
    # with the relaxed rounds of the run that found the case (a relaxed plan's
    # slack the same all along): planner.relax_fade changed the robots' paths
    s = manet_sim.simulate(manet_sim.load_scenario(
        {**TURNED_ROUND, "planner": {"relax_fade": 1.0}})).summary
    assert [r["id"] for r in s["robots"] if r["arrival_s"] is None] == [9]


# random-swap/10, layout 205, 20 % loss (held out of the suite): robot 2's goal
# lies near the edge of its access robot's reach. With a relaxed round's slack
# fading along the horizon even at the goal, each relaxed round pulled it off
# the goal towards that robot and the next one back, and it never counted as
# arrived; an arrived robot keeps the slack the same all along
EDGE_OF_REACH_UNDER_LOSS = {
    "name": "edge-under-loss", "leader": 1, "seed": 205, "algorithm": "adaptive",
    "robot_defaults": {"radius": 0.15}, "time": {"t_max": 47.7}, "radio": {"loss": 0.2},
    "robots": {"generate": "random-swap", "count": 10, "spacing": 1.5, "seed": 205}}


def test_an_arrived_robot_at_the_edge_of_reach_stays_on_its_goal_under_loss(monkeypatch):
    s = manet_sim.simulate(manet_sim.load_scenario(EDGE_OF_REACH_UNDER_LOSS)).summary
    assert s["collisions"] == 0
    assert all(r["arrival_s"] is not None for r in s["robots"]), s["robots"]
    from manet_sim.core import safe_round
    original = safe_round._with

    def fade_at_the_goal_too(pb, **changes):
        if changes.get("soft_near") and changes.get("soft_fade") == 1.0:
            changes["soft_fade"] = 0.25
        return original(pb, **changes)
    monkeypatch.setattr(safe_round, "_with", fade_at_the_goal_too)
    # as in the run that found the case: planner.last_access_unlinked changed
    # the robots' paths under loss
    s = manet_sim.simulate(manet_sim.load_scenario(
        {**EDGE_OF_REACH_UNDER_LOSS, "planner": {"last_access_unlinked": False}})).summary
    assert [r["id"] for r in s["robots"] if r["arrival_s"] is None] == [2]
