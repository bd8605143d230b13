"""A crashed robot's last plan, sent on by the neighbours that heard it
(docs/safety.md, Crash): a robot that never heard the crashed one learns
what it coasts on before it can run into it, and a decision made without
it is revised before its commit instant."""

from pathlib import Path

import pytest

import manet_sim


def _generated(family, count, seed, t_fail, fail):
    layout = {"generate": family, "count": count, "spacing": 1.5}
    if family == "random-swap":
        layout["seed"] = seed
    return {"name": "crash", "leader": 1, "seed": seed, "algorithm": "adaptive",
            "robot_defaults": {"radius": 0.15}, "time": {"t_max": 40.0},
            "robots": layout, "events": [{"t": t_fail, "fail": fail}]}


@pytest.mark.parametrize("family, count, seed, t_fail, fail", [
    # robot 5 fails out of robot 4's range with robots 6 and 9 near it;
    # robot 4 drove into it at 0.054 m
    ("random-swap", 9, 13, 2.2, 5),
    # robot 3 fails out of robot 1's range; robot 1 held its plan but, not
    # expecting to hear it, drove into it where it came to rest
    ("random-swap", 6, 11, 2.9, 3),
    # robot 6 fails out of robot 9's range
    ("random-swap", 12, 14, 3.0, 6),
])
def test_a_robot_that_never_heard_a_crashed_one_keeps_clear_of_it(family, count, seed, t_fail,
                                                                  fail):
    s = manet_sim.simulate(manet_sim.load_scenario(
        _generated(family, count, seed, t_fail, fail))).summary
    assert s["robots_failed"] == [fail]
    assert s["solver"]["relayed"] > 0
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])


@pytest.mark.parametrize("algorithm, revised", [
    # robot 4 waits for its access robot's plan; robot 2's plan comes meanwhile
    ("adaptive", False),
    # nobody waits: robot 4 decides before robot 2's plan comes, and revises
    ("collision-only", True),
])
def test_a_robot_that_crashed_before_its_mid_copy_is_kept_clear_of(algorithm, revised):
    # head-on/4: robot 2 fails at 1.7 s, after its PLAN of round 3 (sent
    # while robot 4 was out of its range) and before its mid copy at 2.0 s,
    # when robot 4 is in range. Robots 1 and 3, whose mid copy of robot 2 did
    # not come, send its plan on. Without that, robot 4 decided round 4
    # without robot 2 and came 0.009 m too close to where it came to rest.
    doc = _generated("head-on", 4, 0, 1.7, 2)
    doc["algorithm"] = algorithm
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["robots_failed"] == [2]
    assert s["solver"]["relayed"] > 0
    if revised:
        assert s["solver"]["revised"] > 0
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])


@pytest.mark.parametrize("delay", [None, {"model": "uniform", "low": 0.001, "high": 0.02}])
def test_a_run_without_faults_relays_and_revises_nothing(delay):
    # a robot is relayed only when its mid copy, or all of a round, did not
    # come where the model's radio would have carried it, or when a PLAN
    # says its sender lacked a plan that radio would have carried to it
    import yaml
    path = Path(__file__).resolve().parents[1] / "scenarios" / "paper-16-robots.yaml"
    doc = yaml.safe_load(path.read_text())
    if delay is not None:
        doc["radio"]["delay"] = delay
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["solver"]["relayed"] == 0
    assert s["solver"]["revised"] == 0


def test_a_robot_taken_for_crashed_is_taken_so_until_it_is_heard_again(monkeypatch):
    # random-swap/12 seed 5, the leader failing at 3.6 s: robot 7 takes it
    # for crashed near where it comes to rest, searches along the edge of
    # its access robot's reach (planner.search), out of sensor range, and
    # comes back; with nothing left to show the leader near, it planned
    # through it and collided (0.077 m deep)
    from manet_sim.world import safe_planning as sp
    remembered = []
    original = sp.SafeRoundPlanner._taken_for_crashed

    def spy(self, j, latest_round, k, expected):
        answer = original(self, j, latest_round, k, expected)
        if answer and not expected:
            remembered.append((self.agent.id, self.team[j].id))
        return answer

    monkeypatch.setattr(sp.SafeRoundPlanner, "_taken_for_crashed", spy)
    s = manet_sim.simulate(manet_sim.load_scenario(
        _generated("random-swap", 12, 5, 3.6, 1))).summary
    assert s["robots_failed"] == [1]
    assert (7, 1) in remembered  # only the memory showed robot 1 near robot 7
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
