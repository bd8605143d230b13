"""Faults end to end: lossy and bursty radios, a crashed robot, a failed
leader. The planner's rules for missing plans and failed solves must keep
every other robot moving safely."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from manet_sim import load_scenario, simulate
from manet_sim.scenario.model import BurstLoss, Event, UniformDelay

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"


def paper_4(**radio):
    s = load_scenario(PAPER_4)
    return dataclasses.replace(s, radio=dataclasses.replace(
        s.radio, delay=UniformDelay(0.001, 0.02), **radio))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scenario_1_under_20_percent_loss_completes_without_collision(seed):
    result = simulate(dataclasses.replace(paper_4(loss=0.2), seed=seed))
    s = result.summary
    assert s["collisions"] == 0 and s["min_distance_m"] >= 0.3
    # no deadlock, and no more than half again the loss-free 10.8 s (seed 2 takes 15.0 s)
    assert s["travel_time_s"] is not None and s["travel_time_s"] < 1.5 * 10.8
    assert s["messages_lost"] > 0.1 * (s["messages_delivered"] + s["messages_lost"])


BURSTS = BurstLoss(p_bad=0.05, p_good=0.25)


def test_scenario_1_under_bursty_loss_completes_without_collision():
    for seed in range(8):
        s = simulate(dataclasses.replace(paper_4(burst=BURSTS), seed=seed)).summary
        assert s["collisions"] == 0 and s["feasible"], seed


def test_scenario_1_under_bursty_loss_keeps_its_links():
    # a robot out of reach after a lost plan plans its way back: a relaxed
    # plan's slack shrinks along the horizon (planner.relax_fade)
    failure = [simulate(dataclasses.replace(paper_4(burst=BURSTS), seed=seed)).summary[
        "comm_failure_pct"] for seed in range(8)]
    assert np.mean(failure) < 5.0


def test_a_robot_that_missed_syncs_keeps_to_an_access_robot_whose_plans_still_come(
        monkeypatch):
    # bursts can take every beacon of a robot whose PLANs still come: a PLAN
    # shows the last access robot is near as well as a beacon does
    import manet_sim.world.safe_planning as sp
    seen = []
    original = sp.SafeRoundPlanner._access

    def spy(self):
        found = original(self)
        r = self.agent.router
        if (r.access is None or not r.connected) and r.last_access is not None and \
                not r.is_leader:
            info = self.agent.neighbours.get(r.last_access)
            period = 2 * self.time.beacon_period
            plan_at = self._plan_heard_at.get(self._index_of[r.last_access], -np.inf)
            if info is not None and info.layer is not None and info.layer < r.n and \
                    self.env.now - info.heard_at > period and self.env.now - plan_at <= period:
                seen.append(found)
        return found

    monkeypatch.setattr(sp.SafeRoundPlanner, "_access", spy)
    simulate(paper_4(burst=BURSTS))
    assert seen and all(found is not None for found in seen)


def test_a_crashed_robot_stays_put_and_the_others_get_past_it():
    scenario = dataclasses.replace(load_scenario(PAPER_4), events=(Event(3.0, "fail", 4),))
    result = simulate(scenario)
    s, trace = result.summary, result.trace
    assert s["robots_failed"] == [4] and s["travel_time_s"] is None
    assert s["travel_time_survivors_s"] is not None and s["collisions"] == 0
    k = trace.ids.index(4)
    stopped = np.flatnonzero(np.linalg.norm(trace.vel[:, k], axis=1) < 1e-9)
    after = stopped[stopped > np.searchsorted(trace.t, 3.0)]
    assert len(after) and np.allclose(trace.pos[after, k], trace.pos[after[0], k])
    assert not trace.alive[-1, k]


def test_a_failed_leader_is_replaced_and_the_team_goes_on_safely():
    scenario = dataclasses.replace(load_scenario(PAPER_4), events=(Event(3.0, "fail", 1),))
    result = simulate(scenario)
    s, trace = result.summary, result.trace
    assert s["robots_failed"] == [1] and s["collisions"] == 0
    later = trace.t > 6.0
    assert set(trace.leader[later].tolist()) == {trace.ids.index(2)}  # the next in order
    arrived = {r["id"]: r["arrival_s"] for r in s["robots"]}
    assert arrived[2] is not None and arrived[4] is not None
    # robot 3's goal is 4.7 m from robot 2's: only robot 1's goal could relay
    # it, so once it has lost its chain it makes for its goal disconnected
    # (C_com is empty) or waits at the edge of range; either way it is safe


def test_a_crash_at_the_end_of_the_16_robot_column_lets_everyone_else_arrive():
    path = ROOT / "scenarios" / "paper-16-robots.yaml"
    scenario = dataclasses.replace(load_scenario(path), events=(Event(4.0, "fail", 14),))
    s = simulate(scenario).summary
    assert s["robots_failed"] == [14] and s["collisions"] == 0
    assert s["travel_time_survivors_s"] is not None


def test_plan_copies_repeat_each_plan_and_cut_stale_rounds_under_loss():
    stale = {1: 0, 2: 0}
    for seed in range(4):  # stale rounds summed over seeds: one seed's loss draws vary a lot
        lossy = dataclasses.replace(paper_4(loss=0.3), seed=seed)
        once = simulate(lossy)
        twice = simulate(dataclasses.replace(lossy, planner=dataclasses.replace(
            lossy.planner, plan_copies=2)))
        start = len(lossy.robots)  # each robot announces its resting start once
        # per round: the plan, plan_copies - 1 repeats, and the mid copy of the plan
        # before (the round the end of the run cuts short, one per robot, is not
        # logged); and the answers to neighbours whose PLAN showed a lost one, the
        # plans of neighbours sent on, and revised PLANs (each sent at least twice)
        for result, per_round in ((once, 2), (twice, 3)):
            rounds = len(result.trace.rounds.rows)
            solver = result.summary["solver"]
            resent = solver["resent"]
            sent = (result.summary["traffic"]["PLAN"]["sent"] - resent - solver["relayed"]
                    - max(per_round - 1, 2) * solver["revised"])
            assert resent > 0  # 30 % loss: some PLAN goes missing
            assert per_round * rounds + start <= sent <= per_round * (rounds + start) + start
            assert result.summary["collisions"] == 0
            stale[per_round - 1] += solver["stale_rounds"]
    assert stale[2] < 0.75 * stale[1]


def test_plan_copies_must_fit_in_the_wait():
    from manet_sim import ScenarioError
    doc = {"name": "c", "leader": 1, "planner": {"plan_copies": 30, "copy_gap": 0.01},
           "robots": [{"id": 1, "start": [0, 0], "goal": [1, 0]}]}
    with pytest.raises(ScenarioError, match="planner.copy_gap: expected the last copy"):
        load_scenario(doc)


def test_the_16_robot_column_keeps_its_links_when_plans_come_late():
    # With 1-20 ms delays a robot sometimes decides before its access robot's
    # newer plan arrives. This seed once left robot 6 just beyond Rbar of
    # robot 8 and cut nine robots off for 2.5 s (7.8 % comm failure), when
    # the planner kept only 2 cm inside the reach of a moving robot.
    base = load_scenario(ROOT / "scenarios" / "paper-16-robots.yaml")
    delayed = dataclasses.replace(base.radio, delay=UniformDelay(low=0.001, high=0.02))
    s = simulate(dataclasses.replace(base, seed=3390022321504705470, radio=delayed)).summary
    assert s["feasible"] and s["collisions"] == 0
    assert s["comm_failure_pct"] == 0.0
