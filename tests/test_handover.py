"""Handover under `adaptive` with the `safe` planner: which relays a robot
may stay near, and three layouts whose last robot used to wait for ever
(docs/safety.md, Connectivity stalls)."""

from types import SimpleNamespace

import pytest

import manet_sim
from manet_sim.world.planning import handover_candidates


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


@pytest.mark.parametrize("count, seed", [(6, 3), (12, 2), (12, 6)])
def test_a_layout_whose_last_robot_used_to_wait_for_ever_finishes(count, seed):
    # 6 / 3: robot 5's goal is 3.19 m from the leader and only robot 6, one
    # layer deeper and at rest at its goal, can relay it there. 12 / 2: robot
    # 12 rests 2.995 m from robot 11, inside the 2 cm rest margin, and robot 7
    # needs it as its relay (planner.keep_reach). 12 / 6: robot 6's goal is
    # within reach only of its children 4 and 12; robot 4, at its goal, stays
    # near robot 5 instead once robot 6's PLAN says it is stalled, and so can
    # be robot 6's deeper relay
    doc = {"name": "handover", "leader": 1, "seed": seed, "algorithm": "adaptive",
           "robot_defaults": {"radius": 0.15}, "time": {"t_max": 40.0},
           "robots": {"generate": "random-swap", "count": count, "spacing": 1.5, "seed": seed}}
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["collisions"] == 0
    assert all(r["arrival_s"] is not None for r in s["robots"]), s["robots"]
    assert s["comm_failure_pct"] <= 1.0  # issue 13's bar for comm failure
