"""The safe planner's shell with lost and late messages: "not heard" is read
as "out of range" only when nothing at all says the neighbour was near
(docs/safety.md, loss), and a robot plans against the newest plan of its
access robot whenever it comes in time."""

import dataclasses
from pathlib import Path

import numpy as np

import manet_sim
import manet_sim.world.safe_planning as sp

PAPER_16 = Path(__file__).resolve().parents[1] / "scenarios" / "paper-16-robots.yaml"


def lossy(loss=0.3, t_max=8.0):
    base = manet_sim.load_scenario(PAPER_16)
    return dataclasses.replace(base, radio=dataclasses.replace(base.radio, loss=loss),
                               time=dataclasses.replace(base.time, t_max=t_max))


def _without_relays_of_common_neighbours(monkeypatch):
    """Switch off the plans common neighbours send on for a PLAN that lacked
    one (``_relay_unheld``): the loss draws of the runs before them, in
    which the cases these tests pin arise."""
    monkeypatch.setattr(sp.SafeRoundPlanner, "_relay_unheld", lambda self, x, msg: None)


def test_a_neighbour_heard_lately_whose_plan_was_lost_blocks_the_round(monkeypatch):
    """Every time a robot lacks a neighbour's previous plan although it
    holds the neighbour's PLAN of this round, or one of its beacons of the
    last half round, the neighbour counts as expected, and the round keeps
    the committed trajectory. Some of those cases are seen by nothing else
    (not sensed, not predicted in range): without this rule they would
    have been skipped."""
    cases, only_by_hearing, unsafe = [], [], []
    original_inputs = sp.SafeRoundPlanner._inputs
    original_should = sp.SafeRoundPlanner._should_have_heard

    def inputs(self, k, t_start, t_commit, access, aim, detour=False):
        inp = original_inputs(self, k, t_start, t_commit, access, aim, detour)
        sensed = set(self._sensed(self.agent.index).tolist())
        for nb in inp.neighbours:
            if nb.previous is not None:
                continue
            info = self.agent.neighbours.get(self.team[nb.index].id)
            heard = self.latest.get(nb.index, -1) >= k or (
                info is not None and info.heard_at >= t_start - sp.RECENT_BEACON * self.time.Tc)
            if heard:
                cases.append((k, self.agent.index, nb.index))
                if not nb.expected:
                    unsafe.append((k, self.agent.index, nb.index))
                latest = self.latest.get(nb.index)
                predicted = latest is not None and original_should(
                    self, nb.index, self.plans[nb.index][latest], latest + 1, t_commit, k) \
                    if latest is not None and latest in self.plans.get(nb.index, {}) else False
                if nb.index not in sensed and not predicted:
                    only_by_hearing.append((k, self.agent.index, nb.index))
        return inp

    monkeypatch.setattr(sp.SafeRoundPlanner, "_inputs", inputs)
    s = manet_sim.simulate(lossy()).summary
    assert cases and not unsafe
    assert only_by_hearing  # the rule is what catches these
    assert s["collisions"] == 0


def test_a_robot_missing_from_a_neighbours_plan_or_beacon_sends_its_own_again(monkeypatch):
    """A PLAN whose ``holds``, or a beacon whose ``heard``, leaves out a robot
    makes that robot send its newest plan again (ANSWER_COPIES times, after
    its committed plan to a PLAN of the round it has decided too), at most
    once per RESEND_GAP; one that names it changes nothing."""
    sent = []       # (time, robot, PLANs sent): every answer
    triggers = []   # (kind, the robot was named in the message, it answered)
    original_answer = sp.SafeRoundPlanner._answer
    original_plan = sp.SafeRoundPlanner._answer_if_unheard
    original_beacon = sp.SafeRoundPlanner.on_beacon

    def answer(self, committed=None):
        before = self.log.resent
        original_answer(self, committed)
        if self.log.resent > before:
            sent.append((self.env.now, self.agent.id, self.log.resent - before))

    def spy(kind, original, named):
        def wrapped(self, msg):
            before = len(sent)
            original(self, msg)
            triggers.append((kind, named(self, msg), len(sent) > before))
        return wrapped

    monkeypatch.setattr(sp.SafeRoundPlanner, "_answer", answer)
    monkeypatch.setattr(sp.SafeRoundPlanner, "_answer_if_unheard", spy(
        "plan", original_plan, lambda self, m: m.holds is None or self.agent.id in m.holds))
    monkeypatch.setattr(sp.SafeRoundPlanner, "on_beacon", spy(
        "beacon", original_beacon, lambda self, m: m.heard is None or self.agent.id in m.heard))
    s = manet_sim.simulate(lossy()).summary
    assert sent and s["solver"]["resent"] == sum(count for _, _, count in sent)
    assert {count for _, _, count in sent} == {sp.ANSWER_COPIES, sp.ANSWER_COPIES + 1}
    assert not any(answered for _, named, answered in triggers if named)
    assert {kind for kind, _, answered in triggers if answered} == {"plan", "beacon"}
    by_robot = {}
    for t, robot, _ in sent:
        by_robot.setdefault(robot, []).append(t)
    for times in by_robot.values():
        assert np.all(np.diff(times) >= sp.RESEND_GAP - 1e-12)


def test_without_loss_a_plan_holds_every_neighbour_in_range(monkeypatch):
    """No loss: every PLAN lists the robots in range whose plans it got, so a
    robot answers a PLAN that lacks it only when it was out of range of that
    PLAN's sender both when it sent its previous plan and when it sent the
    mid copy of it: robots that have just come into range."""
    answers = []
    original = sp.SafeRoundPlanner._answer_if_unheard

    def spy(self, msg):
        if msg.holds is not None and self.agent.id not in msg.holds:
            answers.append((self.agent.index, self._index_of[msg.robot], msg.round))
        return original(self, msg)
    monkeypatch.setattr(sp.SafeRoundPlanner, "_answer_if_unheard", spy)
    scenario = lossy(loss=0.0)
    result = manet_sim.simulate(scenario)
    assert answers  # such meetings happen in this run, so the check below says something
    tc, reach = scenario.time.Tc, 3.0
    offset = scenario.planner.wait_fraction * tc
    t, pos = np.asarray(result.trace.t), np.asarray(result.trace.pos)
    for me, other, k in answers:
        for sent in ((k - 1) * tc + offset, k * tc):  # the previous plan, then its mid copy
            i = int(np.argmin(np.abs(t - sent)))
            assert abs(t[i] - sent) < 1e-9
            assert np.hypot(*(pos[i, me] - pos[i, other])) > reach, (me, other, k, sent)


def test_a_robot_plans_against_its_access_robots_plan_whenever_it_comes_in_time(monkeypatch):
    """The access robot may change while a robot waits for its plan (a SYNC
    arrives); the robot then waits for the new access robot's plan. So no
    robot decides without the round's plan of an access robot that plans
    before it while that plan was still to come before the deadline."""
    scenario = lossy(loss=0.0, t_max=12.0)
    scenario = dataclasses.replace(scenario, radio=dataclasses.replace(
        scenario.radio, delay=manet_sim.scenario.model.UniformDelay(low=0.001, high=0.02)))
    arrivals, decisions = {}, []
    on_plan, inputs = sp.SafeRoundPlanner.on_plan, sp.SafeRoundPlanner._inputs

    def spy_plan(self, msg):
        arrivals.setdefault((self.agent.index, self._index_of[msg.robot], msg.round),
                            self.env.now)
        return on_plan(self, msg)

    def spy_inputs(self, k, t_start, t_commit, access, aim, detour=False):
        if access is not None and self._plans_before_me(access):
            decisions.append((self.agent.index, access, k, self.env.now,
                              t_commit - self.cfg.compute_time))
        return inputs(self, k, t_start, t_commit, access, aim, detour)

    monkeypatch.setattr(sp.SafeRoundPlanner, "on_plan", spy_plan)
    monkeypatch.setattr(sp.SafeRoundPlanner, "_inputs", spy_inputs)
    manet_sim.simulate(scenario)
    assert len(decisions) > 100
    late = [(me, acc, k) for me, acc, k, now, deadline in decisions
            if now < arrivals.get((me, acc, k), np.inf) <= deadline]
    assert not late


# found by tests/test_safety.py: robot 3 heard robot 4's beacon, but every
# copy of robot 4's plans was lost, and it planned as if robot 4 were not there
BEACON_ONLY = {
    "name": "beacon-only", "leader": 1, "seed": 0, "algorithm": "adaptive",
    "time": {"t_max": 25.0, "sample_step": 0.01},
    "radio": {"delay": {"model": "uniform", "low": 0.001, "high": 0.015625}, "loss": 0.2},
    "robots": [{"id": 1, "start": [0.0, 0.0], "goal": [0.0, 0.0]},
               {"id": 2, "start": [3.0, 0.0], "goal": [1.2, 0.0]},
               {"id": 3, "start": [2.4, 0.0], "goal": [0.0, 1.2]},
               {"id": 4, "start": [0.0, 3.6], "goal": [0.6, 0.0]},
               {"id": 5, "start": [0.6, 0.0], "goal": [1.8, 0.0]}]}


def test_a_neighbour_heard_only_by_its_beacon_is_not_left_out(monkeypatch):
    left_out, beacon_only = [], []
    original = sp.SafeRoundPlanner._inputs

    def inputs(self, k, t_start, t_commit, access, aim, detour=False):
        inp = original(self, k, t_start, t_commit, access, aim, detour)
        there = {nb.index for nb in inp.neighbours}
        for rid, info in self.agent.neighbours.items():
            j = self._index_of[rid]
            if info.heard_at >= t_start - sp.RECENT_BEACON * self.time.Tc:
                if j not in there:
                    left_out.append((k, self.agent.index, j))
                elif not self.plans.get(j):
                    beacon_only.append((self.agent.index, k))
        return inp

    monkeypatch.setattr(sp.SafeRoundPlanner, "_inputs", inputs)
    # without the answers to beacons (which here get robot 4's plan to robot 3 in time),
    # so that the case arises
    monkeypatch.setattr(sp.SafeRoundPlanner, "on_beacon", lambda self, beacon: None)
    # nor the plans common neighbours send on for a PLAN that did not hold robot 3
    _without_relays_of_common_neighbours(monkeypatch)
    # seed 3: robot 4 has robot 3's beacon in round 4 and no plan of it at all
    # (the layout's own seed gave the case before relayed plans changed the loss draws)
    result = manet_sim.simulate(manet_sim.load_scenario({**BEACON_ONLY, "seed": 3}))
    assert not left_out
    assert result.summary["collisions"] == 0
    # a robot that held no plan of a neighbour whose beacon it had kept its trajectory
    status = {(r[0], r[1]): r[4] for r in result.trace.rounds.rows}
    assert beacon_only
    assert all(status[key] == "blocked" for key in beacon_only)


# the suite's held-out random-swap/6 seed 8 under bursty loss: every copy of
# robot 3's start and mid copy of round 0 was lost to robot 5, 1.54 m away
# and not yet sensed, so robot 5 planned round 0 as if robot 3 were not
# there and came 0.005 m too close to it
BURST_ROUND_0 = {"name": "burst-round-0", "leader": 1, "algorithm": "adaptive", "seed": 8,
                 "robot_defaults": {"radius": 0.15}, "time": {"t_max": 35.0},
                 "robots": {"generate": "random-swap", "count": 6, "spacing": 1.5, "seed": 8},
                 "radio": {"burst": {"p_bad": 0.05, "p_good": 0.25}}}


def test_a_decision_made_without_a_neighbour_whose_messages_were_lost_is_revised(monkeypatch):
    revised = []
    original = sp.SafeRoundPlanner._revise

    def spy(self, w):
        before = self.log.revised
        yield from original(self, w)
        if self.log.revised > before:
            revised.append((self.agent.id, w.k, w.decision.status))

    monkeypatch.setattr(sp.SafeRoundPlanner, "_revise", spy)
    s = manet_sim.simulate(manet_sim.load_scenario(BURST_ROUND_0)).summary
    # robot 3 answers robot 5's PLAN (which did not hold it) with the plan it
    # is committed to, and robot 5, whose decision crossed the line it would
    # have had to keep, keeps its trajectory instead
    assert (5, 0, "blocked") in revised
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])


def _mid_copy_checks(monkeypatch):
    """Ask ``_mid_copy_due`` of every neighbour whose plan of round k - 2
    the robot holds, whether its round-(k - 1) plan came or not: (robot,
    neighbour, round, said due, the round-(k - 1) plan is held, any other
    sign says it is near)."""
    asked = []
    original = sp.SafeRoundPlanner._inputs

    def inputs(self, k, t_start, t_commit, access, aim, detour=False):
        inp = original(self, k, t_start, t_commit, access, aim, detour)
        for nb in inp.neighbours:
            older = self.plans.get(nb.index, {}).get(k - 2)
            if older is None:
                continue
            due = self._mid_copy_due(nb.index, older, k - 2, t_start, t_commit, k)
            held = self.plans[nb.index].get(k - 1) is not None
            other_sign = nb.sensed is not None or self._heard_since(nb.index, k, t_start) or \
                self._should_have_heard(nb.index, older, k - 1, t_commit, k)
            asked.append((self.agent.index, nb.index, k, due, held, other_sign))
        return inp

    monkeypatch.setattr(sp.SafeRoundPlanner, "_inputs", inputs)
    return asked


def test_a_mid_copy_said_due_always_comes_without_loss(monkeypatch):
    """The bound behind ``_mid_copy_due`` (where a neighbour can be at t_k,
    known from its plan of two rounds before and a_max) is sound: without
    loss, a neighbour it says was in range has its round-(k - 1) plan held.
    Under 1-20 ms delays, on the 16-robot scenario."""
    asked = _mid_copy_checks(monkeypatch)
    scenario = lossy(loss=0.0, t_max=12.0)
    scenario = dataclasses.replace(scenario, radio=dataclasses.replace(
        scenario.radio, delay=manet_sim.scenario.model.UniformDelay(low=0.001, high=0.02)))
    manet_sim.simulate(scenario)
    due = [a for a in asked if a[3]]
    assert len(due) > 100 and any(not a[3] for a in asked)
    assert all(a[4] for a in due)


# the random swap of 10 robots, layout seed 104, under bursty loss: robot 1
# held robot 7's plan of round 2, lost every copy of its round-3 plan, its
# mid copy and its beacons while 2.2 m from it, and planned round 4 as if it
# were out of range; the two came to 0.07 m of each other and stayed there
BURST_MID_COPY = {"name": "burst-mid-copy", "leader": 1, "algorithm": "adaptive", "seed": 104,
                  "robot_defaults": {"radius": 0.15}, "time": {"t_max": 45.6},
                  "robots": {"generate": "random-swap", "count": 10, "spacing": 1.5,
                             "seed": 104},
                  "radio": {"burst": {"p_bad": 0.05, "p_good": 0.25}}}


def test_a_neighbour_whose_mid_copy_was_due_is_not_taken_for_out_of_range(monkeypatch):
    asked = _mid_copy_checks(monkeypatch)
    # without the plans common neighbours send on (_relay_unheld), which give
    # robot 1 robot 7's plan in time here, so that the case arises
    _without_relays_of_common_neighbours(monkeypatch)
    s = manet_sim.simulate(manet_sim.load_scenario(BURST_MID_COPY)).summary
    # the sign is what told robot 1 that robot 7 was near in round 4
    assert (0, 6, 4, True, False, False) in asked
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    assert s["feasible"]


# a fresh probe of the suite found it (held-out random-swap/8, layout seed 603):
# robot 4 came into robot 2's range; every PLAN copy of it to robot 2 before
# round 5 was lost, and its SYNC at 2.502 s was all that came
SYNC_ONLY = {"name": "sync-only", "leader": 1, "algorithm": "adaptive", "seed": 603,
             "robot_defaults": {"radius": 0.15}, "time": {"t_max": 38.4},
             "robots": {"generate": "random-swap", "count": 8, "spacing": 1.5, "seed": 603},
             "radio": {"loss": 0.2}}


def test_a_neighbour_heard_only_by_its_sync_is_not_taken_for_out_of_range(monkeypatch):
    s = manet_sim.simulate(manet_sim.load_scenario(SYNC_ONLY)).summary
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    assert s["feasible"]
    # without the sign, robot 2 plans round 5 as if robot 4 were out of range;
    # from then on their committed trajectories cross, and only the plan that
    # breaks their braking lines least (below) keeps them apart
    from manet_sim.core import safe_round
    _without_relays_of_common_neighbours(monkeypatch)
    monkeypatch.setattr(sp.SafeRoundPlanner, "on_sync", lambda self, msg: None)
    s = manet_sim.simulate(manet_sim.load_scenario(SYNC_ONLY)).summary
    assert s["collisions"] == 0
    monkeypatch.setattr(safe_round, "_least_broken", _never)
    s = manet_sim.simulate(manet_sim.load_scenario(SYNC_ONLY)).summary
    assert s["collision_pairs"] == [[2, 4]]


def _never(base, braking):
    from manet_sim.core.safe_round import Solution
    return Solution(False, None, np.inf, 0.0, 0, -1)


# random-swap/8, layout seed 604, bursts: robot 8 heard nothing of robot 1
# for a round, and from then on their committed trajectories cross. Robot 1
# gives way on its side of the lines between their braking trajectories;
# robot 8, squeezed by robot 4's line as well, finds no plan on its side and
# takes the one that breaks them least (safe_round._least_broken) instead of
# keeping its trajectory into robot 1 (docs/safety.md, loss)
SQUEEZED = {"name": "squeezed", "leader": 1, "algorithm": "adaptive", "seed": 604,
            "robot_defaults": {"radius": 0.15}, "time": {"t_max": 44.6},
            "robots": {"generate": "random-swap", "count": 8, "spacing": 1.5, "seed": 604},
            "radio": {"burst": {"p_bad": 0.05, "p_good": 0.25}}}


def test_a_robot_that_cannot_keep_to_its_braking_lines_breaks_them_least(monkeypatch):
    from manet_sim.core import safe_round
    s = manet_sim.simulate(manet_sim.load_scenario(SQUEEZED)).summary
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    # with the plans common neighbours send on for a PLAN that lacked one
    # (_relay_unheld) the case no longer arises here; without them it does
    _without_relays_of_common_neighbours(monkeypatch)
    s = manet_sim.simulate(manet_sim.load_scenario(SQUEEZED)).summary
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    monkeypatch.setattr(safe_round, "_least_broken", _never)
    s = manet_sim.simulate(manet_sim.load_scenario(SQUEEZED)).summary
    assert s["collision_pairs"] == [[1, 8]]


# found by a random search of lossy teams (layout as drawn, so the case arises):
# robot 5 lost every message of robot 8 for four rounds while in range and
# not yet sensed, took it for out of range, and drove into it (-0.271 m).
# Robot 5's PLANs say it did not hold robot 8's plan; a common neighbour
# that holds it now sends it on (_relay_unheld)
LONG_BURST = {
    "name": "long-burst", "leader": 1, "seed": 151, "algorithm": "adaptive",
    "time": {"t_max": 25.0, "sample_step": 0.01},
    "radio": {"delay": {"model": "uniform", "low": 0.001, "high": 0.0067869645208932915},
              "burst": {"p_bad": 0.05, "p_good": 0.25}},
    "robots": [
        {"id": 1, "start": [1.029539216928848, 2.2428238326509873],
         "goal": [1.1361163877701719, 3.720320518322867]},
        {"id": 2, "start": [4.760969006200654, 3.515230025851825],
         "goal": [4.832408832057216, 1.2553383451582374]},
        {"id": 3, "start": [-0.12665390795511136, 3.5466080384211742],
         "goal": [3.7253640820688463, 5.849889393912642]},
        {"id": 4, "start": [5.848124248186614, 3.461559928371241],
         "goal": [2.516175551690487, 5.964786258913399]},
        {"id": 5, "start": [1.3474243556737286, 1.2919537182707617],
         "goal": [5.973313628903836, 4.990750792533319]},
        {"id": 6, "start": [2.2701547210793995, 2.3352764350735553],
         "goal": [1.2333573072419246, 1.2870649284949427]},
        {"id": 7, "start": [3.424735809381475, 2.4079621477250104],
         "goal": [4.919537550536108, 0.07129744879891226]},
        {"id": 8, "start": [3.4410438784580455, 6.116598194056874],
         "goal": [3.7326963181365764, 0.052784331514564464]}]}


def test_a_neighbour_whose_every_message_is_lost_for_rounds_is_still_kept_clear_of(monkeypatch):
    sent_on = []
    original = sp.SafeRoundPlanner._send_on

    def send_on(self, j, round_, traj, copies=1):
        sent_on.append((self.agent.id, self.team[j].id, copies))
        return original(self, j, round_, traj, copies)

    monkeypatch.setattr(sp.SafeRoundPlanner, "_send_on", send_on)
    s = manet_sim.simulate(manet_sim.load_scenario(LONG_BURST)).summary
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    # robot 8's plan goes to robot 5 twice, copy_gap apart, where both come in time
    assert (8, sp.RELAY_COPIES) in {(robot, copies) for _, robot, copies in sent_on}
    _without_relays_of_common_neighbours(monkeypatch)
    # with the relaxed rounds of the search that found the case (a relaxed plan's
    # slack the same all along): planner.relax_fade changed the robots' paths
    s = manet_sim.simulate(manet_sim.load_scenario(
        {**LONG_BURST, "planner": {"relax_fade": 1.0}})).summary
    assert [5, 8] in s["collision_pairs"]


def test_a_one_way_dead_link_does_not_make_a_collision(monkeypatch):
    # robots 2 and 3 swap head-on past the resting leader; every message of robot 2
    # to robot 3 is lost (robot 3's to robot 2 come): a loss the models only draw.
    # Without the leader's relays, robot 3 plans as if robot 2 were out of range
    # until its sensors see it, and their committed trajectories cross; robot 2,
    # which holds both, plans on its side of lines between the two braking
    # trajectories (safe_round._braking_lines)
    import manet_sim.world.radio as radio
    original = radio.Radio.transmit

    def transmit(self, sender, message):
        out = original(self, sender, message)
        if out is None or sender != 1:  # robot 2
            return out
        targets, delays = out
        keep = [i for i, t in enumerate(targets) if t != 2]  # robot 3
        if not keep:
            return None
        if not isinstance(delays, float):
            delays = np.asarray(delays)[keep]
        return [targets[i] for i in keep], delays

    monkeypatch.setattr(radio.Radio, "transmit", transmit)
    doc = {"name": "dead-link", "leader": 1, "seed": 1, "algorithm": "adaptive",
           "time": {"t_max": 20.0}, "robot_defaults": {"radius": 0.15},
           "robots": [{"id": 1, "start": [0.0, 1.0], "goal": [0.0, 1.0]},
                      {"id": 2, "start": [-2.0, 0.0], "goal": [2.0, 0.0]},
                      {"id": 3, "start": [2.0, 0.05], "goal": [-2.0, 0.05]}]}
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    # the leader holds both plans and sees from robot 3's PLANs that it lacks
    # robot 2's: it sends robot 2's plans on, and robot 3 keeps its
    # trajectory while robot 2 is near (it waits for good: the price of a
    # link that never comes back)
    assert s["robots"][2]["arrival_s"] is None
    _without_relays_of_common_neighbours(monkeypatch)
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["collisions"] == 0, (s["collision_pairs"], s["min_distance_m"])
    from manet_sim.core import safe_round
    monkeypatch.setattr(safe_round, "_braking_lines", lambda *args: None)
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["collision_pairs"] == [[2, 3]]  # keeping the crossing trajectories



def test_a_subtree_cut_off_by_a_lost_sync_keeps_together():
    # One lost SYNC leaves every robot below it disconnected at once. Each
    # keeps staying near its last access robot although that robot is
    # disconnected too (planner.last_access_unlinked); without the rule the
    # whole column above the lost link planned with no range rows for a
    # round, and the links broke apart for good.
    def failure(seed, unlinked):
        scenario = lossy(loss=0.1, t_max=40.0)
        scenario = dataclasses.replace(
            scenario, seed=seed,
            planner=dataclasses.replace(scenario.planner, last_access_unlinked=unlinked))
        s = manet_sim.simulate(scenario).summary
        assert s["collisions"] == 0
        return s["comm_failure_pct"]

    seeds = (22, 27, 28)
    assert manet_sim.load_scenario(PAPER_16).planner.last_access_unlinked  # the safe default
    assert np.mean([failure(s, True) for s in seeds]) < 5.0
    assert np.mean([failure(s, False) for s in seeds]) > 10.0


def test_a_disconnected_robot_keeps_to_the_relay_it_handed_over_to(monkeypatch):
    # Under bursts the routing of the column's far end times out round after
    # round, and the relays a robot may hand over to are known only while it
    # is connected. Held to its last access robot in every round that timed
    # out, a robot that had handed over was pulled back each time and came
    # to its goal after t_max; keeping the robot its committed plan stays
    # near (SafeRoundPlanner._partner) lets it go on.
    def not_arrived(seed):
        base = manet_sim.load_scenario(PAPER_16)
        scenario = dataclasses.replace(
            base, seed=seed,
            radio=dataclasses.replace(base.radio, burst=dataclasses.replace(
                base.radio.burst, p_bad=0.05, p_good=0.25)))
        s = manet_sim.simulate(scenario).summary
        assert s["collisions"] == 0
        return [r["id"] for r in s["robots"] if r["arrival_s"] is None]

    seeds = (3, 6)
    assert [not_arrived(s) for s in seeds] == [[], []]
    monkeypatch.setattr(sp.SafeRoundPlanner, "_partner", lambda self: None)
    assert all(not_arrived(s) for s in seeds)
