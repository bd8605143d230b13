"""The SimPy shell of the `safe` planner: wait, call the kernel, commit, send.

Round k of robot n (local time t_k = k Tc, commit instant T_k = t_k + S with
S = ``wait_fraction`` Tc) runs in four steps:

1. At t_k it broadcasts its committed trajectory (the one of round k - 1)
   once more: the *mid copy*. Together with the first copy of each plan,
   it bounds how far two robots that hear nothing of each other can be
   apart (docs/safety.md).
   With it, it sends on (``relayed``) the newest plan of each neighbour
   from which nothing came in round k - 1 although that plan puts it in
   radio range (it has crashed, under the model's radio), so that a robot
   that never heard it learns what it coasts on (docs/safety.md, Crash).
2. It waits until t_k + ``delay_bound`` (so that every mid copy sent at t_k
   has arrived), sends on the plan of round k - 1 of each neighbour whose
   mid copy did not come although that plan puts it in range
   (``_relay_unheard``), and waits, at most until T_k less ``compute_time``, for the
   round-k PLAN of the robot whose range it must keep (its access robot
   under `adaptive`, the first tree's under `fixed-topology`, none under
   `collision-only`) when that robot plans before it (Algorithm 3).
   The routing view is read then (not at t_k: this round's SYNC has
   arrived by now); if a SYNC changes the access robot during the wait, it
   waits for the new one's plan instead.
3. It hands what it holds to ``core.safe_round.decide``.
   After ``compute_time`` it broadcasts the decision as its round-k PLAN.
   A plan sent on that comes later and puts the decision in danger makes
   it decide again and broadcast a revised PLAN (``_revise``).
   (In live mode the solve takes real time: a decision ready only after T_k
   is an ``overrun``, and the committed trajectory stays.)
4. At T_k it switches to the decided trajectory.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import simpy

from ..core.corridor import Problem, moves_after
from ..core.memo import IdentityMemo
from ..core.messages import Plan
from ..core.ordering import Rank, plans_before
from ..core.separation import canonical
from ..core.safe_round import THRESHOLD, Neighbour, RoundDecision, RoundInputs, SafeConfig, \
    decide, search_goal, search_turn
from ..core.trajectory import Trajectory, resting
from ..trace import RoundLog
from .planning import TreeView, handover_candidates

KEEP_ROUNDS = 3  # rounds of plans kept per neighbour
STALE_REACH = 0.3  # m less reach towards a moving relay whose plan of this round has not come
STALLED_ROUNDS = 4  # rounds without getting nearer the goal before deeper relays are tried
STALL_PROGRESS = 0.01  # m nearer the goal that counts as progress
WALLED_ROUNDS = 2 * STALLED_ROUNDS  # rounds a robot says it is walled in after its detour found no way
SEARCH_AFTER = 3 * STALLED_ROUNDS  # rounds without getting nearer the goal before a search
RECENT_BEACON = 0.5  # rounds; a beacon heard this recently shows the robot was in range
ANSWER_COPIES = 2  # times an answer is sent
RELAY_COPIES = 2  # times a plan a PLAN lacked is sent on, where the copies come in time
RESEND_GAP = 0.05  # s between two answers to PLANs that did not hold this robot's
AFTER_DELIVERY = 1e-6  # s; decide strictly after the last mid copy can arrive, not at that instant

_AT_ROUND_START = IdentityMemo()  # (plan, t_k) -> where the plan is then (_relay_unheld)


def delay_bound(scenario) -> float:
    """The longest a message can take under the scenario's delay and jitter
    models (for exponential jitter, the mean times JITTER_TAIL: a message
    later than that counts as lost, docs/safety.md)."""
    from ..scenario.model import ConstantDelay, DistanceDelay, ExponentialJitter, UniformDelay, \
        UniformJitter
    r = scenario.radio
    reach = max(rb.params.comm_range for rb in scenario.robots)
    d = r.delay
    base = (d.value if isinstance(d, ConstantDelay) else d.high if isinstance(d, UniformDelay)
            else d.base + d.per_meter * reach if isinstance(d, DistanceDelay) else 0.0)
    j = r.jitter
    extra = (j.max if isinstance(j, UniformJitter) else JITTER_TAIL * j.mean
             if isinstance(j, ExponentialJitter) else 0.0)
    return base + extra + scenario.routing.hop_delay


JITTER_TAIL = 5.0  # exponential jitter beyond this many means is taken as a loss


def team_leash(scenario) -> float:
    """The largest leash for which docs/safety.md's argument holds: two
    robots that heard neither copy of each other's last plan were out of
    radio range at the mid copy; from then on each keeps within the leash of
    where it was, or reaches its next commit instant within u_max S (plus
    the clock skew) and keeps within the leash of that point."""
    robots = scenario.robots
    if scenario.planner.leash > 0:
        return scenario.planner.leash
    if len(robots) < 2:
        return np.inf
    rbar = min(r.params.comm_range for r in robots)
    radii = sorted(r.params.radius for r in robots)
    rsum = radii[-1] + radii[-2]
    u = max(r.params.max_speed for r in robots)
    skew = clock_skew(scenario)
    tc = scenario.time.Tc
    s = scenario.planner.wait_fraction * tc
    leash = (rbar - rsum - u * (2 * s + skew) - THRESHOLD) / 2
    return max(leash, MIN_LEASH)


MIN_LEASH = 0.05  # m; below this the radio is too short for the guarantee (docs/safety.md)


def clock_skew(scenario) -> float:
    """The most two robots' clocks can be apart during the mission (sigma)."""
    offsets = [r.params.clock_offset for r in scenario.robots]
    drift = max(abs(r.params.clock_drift) for r in scenario.robots)
    return (max(offsets) - min(offsets)) + 2 * drift * scenario.time.t_max


class SafeRoundPlanner(TreeView):
    def __init__(self, agent, scenario, sensed, team, log: RoundLog, leash: float,
                 delay: float):
        self.agent = agent
        self.env: simpy.Environment = agent.env
        self.algorithm = scenario.algorithm
        self.time = scenario.time
        self.cfg = scenario.planner
        self.team = team
        self._sensed = sensed
        self.log = log
        self.config = SafeConfig(horizon=self.time.Tp, knots=self.cfg.knots, leash=leash,
                                 relaxed=self.cfg.relaxed, relax_fade=self.cfg.relax_fade,
                                 right_hand=self.cfg.right_hand,
                                 progress=self.cfg.progress_weight,
                                 frozen_after=self.cfg.frozen_after, round_period=self.time.Tc,
                                 goal_tolerance=scenario.goal_tolerance,
                                 keep_reach=self.cfg.keep_reach, lane=self.cfg.lane,
                                 follow_share=self.cfg.follow_share)
        self.commit_offset = self.cfg.wait_fraction * self.time.Tc
        self.delay_bound = delay
        self.skew = clock_skew(scenario)
        self.plans: dict[int, dict[int, Trajectory]] = {}  # robot -> round -> trajectory
        self.latest: dict[int, int] = {}  # robot -> newest round heard
        self.near_of: dict[int, object] = {}  # robot -> whom its newest plan stays near
        self.stalled_of: dict[int, bool] = {}  # robot -> its newest plan says it is stalled
        self.walled_of: dict[int, bool] = {}  # robot -> its newest plan says it is walled in
        self._relayed_for: set = set()  # (k, x, y): y's plan sent on for x's PLAN of round k
        self._unheld_seen: set = set()  # (k, x, holds) of the PLANs _relay_unheld has read
        self._by_round: dict[int, set] = {}  # round -> robots whose plan of it was held
        self._unheld_round = -1  # the newest round _relay_unheld has read a PLAN of
        self.silent: dict[int, float] = {}  # robot -> when a relay last said it fell silent
        self.fixed_access: int | None = None
        self.fixed_layer: int | None = None
        self._waiting: tuple | None = None
        self._index_of = {a.id: a.index for a in team}
        self.round_k: int | None = None
        self._positions: dict[int, np.ndarray] = {}  # round -> own position at its commit
        self._round_seq: int | None = None
        self._own_near = None  # whom the committed trajectory stays near (its PLANs say so)
        self._last_plan: Plan | None = None  # the newest PLAN sent
        self._plan_heard_at: dict[int, float] = {}  # robot -> when a PLAN of it last came
        self._sync_heard_at: dict[int, float] = {}  # robot -> when a SYNC it sent last came
        self.reserve = 0.0  # s kept before the commit for the solve (live mode, where it takes time)
        self._resent_at = -np.inf
        self._closest: tuple[float, int] = (np.inf, 0)  # nearest to the goal so far, and when
        self._crashed: dict[int, int] = {}  # robot -> its newest round, when taken for crashed
        self._searching: tuple | None = None  # (access robot, first round) of a search
        self._detouring = False  # planner.detour: stalled since it last arrived (_detour)
        self._walled_until = -1  # planner.detour: says it is walled in before this round
        self._gap = np.inf  # from the goal at this round's commit instant
        self._revised_round: dict[int, int] = {}  # robot -> newest round whose PLAN came revised
        self._relayed_round: dict[int, int] = {}  # robot -> round of a plan held only as sent on
        self._window: _Window | None = None  # the round decided and not yet committed
        self._mid: Plan | None = None  # the newest mid copy: the plan committed to this round
        # planner.lane: PLANs say where the robot is going, and the lane's offset so far
        self._goal = tuple(float(x) for x in agent.spec.goal) if self.config.lane > 0 else None
        self.goal_of: dict[int, tuple] = {}  # robot -> its goal, as its PLANs say
        self._lane = 0.0

    # --- what the robot announces ---------------------------------------------

    def announce_start(self, k: int) -> None:
        """The committed trajectory before the first round: at rest at the start."""
        me = self.agent.index
        traj = self.agent.kinematics.trajectory[me]
        self._last_plan = Plan(self.agent.id, k - 1, traj, goal=self._goal)
        self.agent.send(self._last_plan)

    # --- the radio ---------------------------------------------------------------

    def heard(self) -> tuple:
        """The robots heard from (beacon or plan) in the last beacon period,
        for this robot's beacon: a neighbour missing from it answers."""
        since = self.env.now - self.time.beacon_period
        beacons = self.agent.neighbours
        return tuple(a.id for a in self.team
                     if self._plan_heard_at.get(a.index, -np.inf) >= since
                     or (a.id in beacons and beacons[a.id].heard_at >= since))

    def on_beacon(self, beacon) -> None:
        """A neighbour's beacon says whom it heard lately: if not this robot,
        although it is in range now (the beacon came), the neighbour may be
        about to plan without it; it gets this robot's newest plan at once
        (docs/safety.md, loss)."""
        if beacon.heard is not None and self.agent.id not in beacon.heard:
            self._answer()

    def on_sync(self, msg) -> None:
        """A SYNC shows its sender in radio range, as a beacon does
        (``_heard_since``): under loss it may be all that comes of a robot
        that has just come into range (docs/safety.md, loss)."""
        j = self._index_of.get(msg.sender)
        if j is not None:
            self._sync_heard_at[j] = self.env.now

    def on_plan(self, msg: Plan) -> None:
        j = self._index_of[msg.robot]
        if msg.relayed:
            self._on_relayed(j, msg)
            return
        self._plan_heard_at[j] = self.env.now
        self.silent.pop(j, None)
        if self._relayed_round.get(j) == msg.round:
            del self._relayed_round[j]
        if msg.revised:
            self._revised_round[j] = msg.round
        if msg.revised or self._revised_round.get(j) != msg.round:
            self._keep(j, msg)  # a copy of the PLAN a revision replaced is not
        if self._window is not None and msg.round == self._window.k - 1:
            self._fresh(j, msg.round)  # an answer to this round's PLAN
        self._answer_if_unheard(msg)
        self._relay_unheld(j, msg)
        if self._waiting is not None:
            k, j_wait, event = self._waiting
            # the robot waited for, or the access robot now (a SYNC came meanwhile)
            if msg.round == k and not event.triggered and (j == j_wait or j == self._access()):
                event.succeed()

    def _keep(self, j: int, msg: Plan) -> None:
        """Hold robot j's plan of ``msg.round`` (the last KEEP_ROUNDS rounds),
        and what its newest plan says."""
        rounds = self.plans.setdefault(j, {})
        rounds[msg.round] = msg.trajectory
        self._holders(msg.round).add(j)
        if msg.goal is not None:
            self.goal_of[j] = msg.goal
        if len(rounds) > KEEP_ROUNDS:
            del rounds[min(rounds)]
        if msg.round >= self.latest.get(j, msg.round):
            self.near_of[j] = msg.near
            self.stalled_of[j] = msg.stalled
            self.walled_of[j] = msg.walled
            self.latest[j] = msg.round

    def _on_relayed(self, j: int, msg: Plan) -> None:
        """A plan of robot j that a neighbour sent on: kept like one heard
        from j (the trajectory is j's, bit for bit) unless it is older than
        what this robot holds; it says nothing of whether j is in range, so
        it neither counts as hearing j nor is answered."""
        if j == self.agent.index or msg.round < self.latest.get(j, msg.round):
            return
        if self.env.now < self.agent.clock.sim_time((msg.round + 1) * self.time.Tc
                                                     + self.commit_offset):
            # before the commit instant of the next round: sent on because its
            # mid copy did not come (_relay_unheard), not because it fell silent
            if msg.round not in self.plans.get(j, {}):
                self._keep(j, msg)
                self._relayed_round[j] = msg.round
                self._fresh(j, msg.round)
            return
        if msg.round == self.latest.get(j) and self._plan_heard_at.get(j, -np.inf) > \
                self.env.now - self.time.Tc:
            return  # it was heard this last round itself: not silent
        self.silent[j] = self.env.now
        if msg.round not in self.plans.get(j, {}):
            self._keep(j, msg)

    def _relay_silent(self, k: int, t_start: float, t_commit: float) -> None:
        """At t_k, send on the newest plan of each neighbour that has fallen
        silent where the model's radio would have carried its messages:
        nothing at all came from it in round k - 1 (no plan copy, mid copy,
        answer or beacon), although its newest plan puts it in radio range
        all the while it would have sent its plan of round k - 1
        (``_should_have_heard``). Under the model's radio it has crashed and
        coasts on that plan, and a robot that never heard it could not tell
        it from one out of range (docs/safety.md, Crash). A robot rightly
        silent is never relayed: a run without faults sends no relay."""
        since = t_start - self.time.Tc
        for j in sorted(self.plans):
            latest = self.latest.get(j)
            traj = None if latest is None else self.plans[j].get(latest)
            if traj is None or latest >= k - 1:
                continue
            info = self.agent.neighbours.get(self.team[j].id)
            if self._plan_heard_at.get(j, -np.inf) >= since or \
                    (info is not None and info.heard_at >= since):
                continue
            if not self._should_have_heard(j, traj, latest + 1, t_commit, k):
                continue
            self._send_on(j, latest, traj)

    def _send_on(self, j: int, round_: int, traj: Trajectory, copies: int = 1) -> None:
        """Relay robot j's plan of ``round_`` as j's own PLAN (flag ``relayed``),
        ``copies`` times, copy_gap apart (each copy counts, as resent ones do)."""
        self.log.relayed += copies
        self._send(Plan(self.team[j].id, round_, traj, near=self.near_of.get(j),
                        stalled=self.stalled_of.get(j, False), relayed=True,
                        goal=self.goal_of.get(j), walled=self.walled_of.get(j, False)), copies)

    def _relay_unheard(self, k: int, t_start: float, own: Trajectory) -> None:
        """Once every mid copy of round k can have come, send on the plan of
        round k - 1 of each neighbour whose mid copy did not come although
        that plan puts it in radio range when it was due: under the model's
        radio it crashed after its last PLAN. A robot that was out of range
        of it then, and never heard it, would plan round k without it; the
        plan sent on reaches it before its commit instant, and it revises
        its decision (``_revise``; docs/safety.md, Crash). Under loss it
        gives that robot a plan it lost. A run without faults relays none."""
        u = self.agent.spec.params.max_speed
        for j in sorted(self.plans):
            traj = self.plans[j].get(k - 1)
            if traj is None or self.latest.get(j) != k - 1 or \
                    self._plan_heard_at.get(j, -np.inf) >= t_start - self.skew:
                continue
            reach = min(self.agent.spec.params.comm_range, self.team[j].spec.params.comm_range)
            gap = traj.state(t_start)[0] - own.state(t_start)[0]
            slack = (u + self.team[j].spec.params.max_speed) * self.skew
            if float(np.hypot(*gap)) > reach - slack - 1e-6:
                continue
            self._send_on(j, k - 1, traj)

    def _fresh(self, j: int, round_: int) -> None:
        """A plan of robot j of ``round_`` came after this robot decided
        without it: revise the decision before the commit instant."""
        w = self._window
        if w is None or w.k - 1 != round_ or j in w.held or w.revising:
            return
        w.revising = True
        self.env.process(self._revise(w))

    def _revise(self, w: "_Window"):
        """Decide round ``w.k`` again, with the plans that came since, once
        every plan sent on by _relay_unheard can have come; if the decision
        changes, broadcast it as a revised PLAN. The lines are computed from
        the same committed trajectories, and there are only more of them, so
        the revision keeps every pair the first decision kept
        (docs/safety.md). Too late to compute before the commit instant: no
        revision, the first decision stands."""
        env, agent = self.env, self.agent
        at = w.t_start + 2 * (self.delay_bound + self.skew + AFTER_DELIVERY)
        if at > env.now:
            yield env.timeout(at - env.now)
        compute = max(self.cfg.compute_time, self.reserve)
        if self._window is not w or not agent.alive or env.now + compute >= w.t_commit:
            return
        if not self._endangered(w):
            return
        inputs = self._inputs(w.k, w.t_start, w.t_commit, w.access, w.aim, w.detour)
        started = time.perf_counter()
        decision = decide(inputs)
        self._lane = decision.lane  # never less than it was (_lane)
        self._note_walled(w.k, decision)
        w.seconds += time.perf_counter() - started
        if self.cfg.compute_time > 0:
            yield env.timeout(self.cfg.compute_time)
        if self._window is not w or not agent.alive or env.now >= w.t_commit or \
                _same(decision.trajectory, w.decision.trajectory):
            return
        self.log.revised += 1
        w.decision = decision
        self._own_near = self._near_after(decision, w.committed, w.own_near)
        plan = Plan(agent.id, w.k, decision.trajectory, near=self._own_near,
                    holds=self._holds(inputs), stalled=self._stalled(w.access), revised=True,
                    goal=self._goal, walled=self._walled(w.k))
        self._last_plan = plan
        self._send(plan, max(self.cfg.plan_copies, ANSWER_COPIES))

    def _endangered(self, w: "_Window") -> bool:
        """The first decision of round ``w.k`` is on the wrong side of a line
        it would have had to keep to with a plan of round k - 1 that came
        after it (or no line can be drawn with that plan). Only then is it
        revised: a neighbour that gets the first PLAN and loses every copy
        of the revised one would hold a plan the robot does not follow."""
        me = self.agent.index
        mine = w.decision.trajectory
        r_me = self.agent.spec.params.radius
        for j in sorted(self.plans):
            theirs = self.plans[j].get(w.k - 1)
            if theirs is None or j in w.held:
                continue
            lines = canonical(me, j, w.committed, theirs, r_me, self.team[j].spec.params.radius,
                              max(w.committed.t_start, theirs.t_start), THRESHOLD, w.t_commit,
                              self.config.follow_share)
            if lines is None or any(_crosses(mine, ln, r_me, w.t_commit) for ln in lines):
                return True
        return False

    def _answer_if_unheard(self, msg: Plan) -> None:
        """A neighbour's PLAN says which robots' previous plans it held. If
        this robot is not among them although it sent one, every copy was
        lost or the two were out of range then; they are in range now (this
        PLAN came), so it sends its newest plan again, ANSWER_COPIES times
        ``copy_gap`` apart, at most once per RESEND_GAP. That gives the
        neighbour this robot's plan, or at least the knowledge that it is
        near, before its next round (docs/safety.md, loss)."""
        if msg.holds is None or self.agent.id in msg.holds or self._last_plan is None:
            return
        if msg.round - 1 > self._last_plan.round:
            return  # nothing of that round to answer with
        mid = self._mid
        # its round-k decision lacked the plan this robot is committed to until
        # its commit instant: that one first, so that it can revise (_fresh)
        self._answer(mid if mid is not None and msg.round == self._last_plan.round ==
                     mid.round + 1 else None)

    def _relay_unheld(self, x: int, msg: Plan) -> None:
        """Robot x's PLAN of round k says it decided without the round-(k - 1)
        plan of a robot y whose mid copy it should have had: that plan and
        x's own put the two in radio range at t_k, when y sent it. So every
        copy was lost on the link from y to x, and x's decision may cross
        y's. This robot, which holds y's plan, sends it on at once, once per
        round and pair: it reaches x on another link, before x's commit
        instant if x decided early enough, and x revises (``_on_relayed``,
        ``_revise``; docs/safety.md, Loss). Under the model's radio x holds
        every such plan, so a run without faults relays none."""
        k = msg.round
        own = self.plans.get(x, {}).get(k - 1)
        if msg.holds is None or own is None or (k, x, msg.holds) in self._unheld_seen:
            return  # the copies of a PLAN say the same
        if k > self._unheld_round:  # forget what is older than the last round
            self._unheld_round = k
            for seen in (self._relayed_for, self._unheld_seen):
                for old in [key for key in seen if key[0] < k - 1]:
                    seen.discard(old)
        self._unheld_seen.add((k, x, msg.holds))
        unheld = self._holders(k - 1) - {self._index_of[r] for r in msg.holds}
        unheld.discard(x)
        if not unheld:
            return
        # it must come before every robot's commit instant of round k: later, a
        # plan sent on says that its robot fell silent (_on_relayed); a second
        # copy goes too where it can come in time as well
        room = self.agent.clock.sim_time(k * self.time.Tc + self.commit_offset) - \
            self.env.now - self.delay_bound - self.skew
        if room <= 0:
            return
        copies = RELAY_COPIES if room > (RELAY_COPIES - 1) * self.cfg.copy_gap else 1
        u_x = self.team[x].spec.params.max_speed
        at_x = self._at_round_start(own, k)
        for y in sorted(unheld):
            theirs = self.plans[y].get(k - 1)
            if theirs is None or (k, x, y) in self._relayed_for:
                continue
            reach = min(self.team[x].spec.params.comm_range, self.team[y].spec.params.comm_range)
            slack = (u_x + self.team[y].spec.params.max_speed) * self.skew
            at_y = self._at_round_start(theirs, k)
            if math.hypot(at_y[0] - at_x[0], at_y[1] - at_x[1]) > reach - slack - 1e-6:
                continue
            self._relayed_for.add((k, x, y))
            self._send_on(y, k - 1, theirs, copies)

    def _holders(self, round_: int) -> set:
        """The robots whose plan of ``round_`` this robot has held (the last
        KEEP_ROUNDS + 1 rounds)."""
        by_round = self._by_round
        found = by_round.get(round_)
        if found is None:
            found = by_round[round_] = set()
            for old in [r for r in by_round if r < round_ - KEEP_ROUNDS]:
                del by_round[old]
        return found

    def _at_round_start(self, traj: Trajectory, k: int) -> np.ndarray:
        """Where ``traj`` is at t_k, on this robot's clock: every PLAN of the
        round asks it of the same plans."""
        t_k = self.agent.clock.sim_time(k * self.time.Tc)
        return _AT_ROUND_START.get((traj,), (t_k,), lambda: traj.state(t_k)[0])

    def _answer(self, committed: Plan | None = None) -> None:
        """Send the newest plan again, ANSWER_COPIES times, at most once per
        RESEND_GAP; first, once, ``committed`` if given."""
        if self._last_plan is None:
            return
        now = self.env.now
        if now - self._resent_at < RESEND_GAP:
            return
        self._resent_at = now
        if committed is not None:
            self.log.resent += 1
            self.agent.send(committed)
        plan = self._last_plan
        self.log.resent += ANSWER_COPIES
        self._send(plan, ANSWER_COPIES)

    def _send(self, plan: Plan, copies: int) -> None:
        """Broadcast ``plan`` now and ``copies - 1`` times more, copy_gap apart."""
        self.agent.send(plan)
        for copy in range(1, copies):
            self.env.timeout(copy * self.cfg.copy_gap).callbacks.append(
                lambda _, plan=plan: self.agent.send(plan))

    # --- the rounds --------------------------------------------------------------

    def start_round(self, k: int) -> None:
        if self.agent.alive:
            self.env.process(self._round(k))

    def _access(self) -> int | None:
        if self.algorithm == "collision-only":
            return None
        if self.algorithm == "fixed-topology":
            return self.fixed_access
        r = self.agent.router
        if r.access is not None and r.connected:
            return self._index_of[r.access]
        found = self._last_access()
        if found is not None and self.cfg.last_access_unlinked:
            partner = self._partner()
            if partner is not None:
                return partner
        return found

    def _partner(self) -> int | None:
        """While disconnected (``planner.last_access_unlinked``): the robot the
        committed trajectory stays near, when it is still heard and its own
        plan does not stay near this robot. That is the access robot or the
        relay the robot last handed over to: without it, a robot that had
        handed over was pulled back to its last access robot in every round
        its routing timed out, where the relays that let it hand over are
        not known (a flaky region under bursts), and came late to its goal."""
        partner = self._own_near
        info = None if partner is None else self.agent.neighbours.get(partner)
        if info is None or not self._heard_lately(partner, info):
            return None
        j = self._index_of[partner]
        return None if self.near_of.get(j) == self.agent.id else j

    def _last_heard(self, robot, info) -> float:
        """When ``robot`` was last heard: its last beacon or PLAN (bursts
        can take every beacon of a robot whose PLANs still come)."""
        return max(info.heard_at, self._plan_heard_at.get(self._index_of[robot], -np.inf))

    def _plans_before_me(self, j: int) -> bool:
        """Robot j plans before this one (Algorithm 3): compared on both
        robots' announcements in the latest beacon before this round, and
        taken to plan first when this robot has not heard that beacon of j
        (``core.ordering.plans_before``)."""
        seq = self._round_seq
        if seq is None or seq not in self.agent.announced_at:
            return True
        mine = Rank.of(self.agent.id, *self.agent.announced_at[seq])
        info = self.agent.beacons.get(self.team[j].id, {}).get(seq)
        other = None
        if info is not None and info.layer is not None:
            other = Rank.of(self.team[j].id, info.layer, info.neighbours)
        return plans_before(mine, other)

    def _no_progress(self) -> bool:
        """No nearer the goal for STALLED_ROUNDS rounds."""
        return self.round_k - self._closest[1] >= STALLED_ROUNDS

    def _detour(self, k: int, access: int | None) -> bool:
        """Under ``planner.detour``: has the robot come no nearer its goal
        for STALLED_ROUNDS rounds since it last arrived, while the robot it
        stays near (if any) reaches the goal? Then its rounds aim along the
        way round the robots at rest near it (``core.safe_round._detour``)
        until it arrives. A robot whose goal lies beyond that robot's reach
        is held by the range constraint, not by robots in its way: it keeps
        the straight aim (the handover and ``_search`` rules are for it),
        and an access robot held so does not wander from its children."""
        if not self.cfg.detour or self._gap <= self.config.goal_tolerance:
            self._detouring = False
        elif self._no_progress():
            self._detouring = True
        return self._detouring and self._reaches_goal(k, access)

    def _note_walled(self, k: int, decision: RoundDecision) -> None:
        """A round whose detour found no way round the robots at rest
        (``RoundDecision.walled``) has the robot say so for WALLED_ROUNDS
        rounds on: long enough for the robots round it to step back and for
        it to get out through a gap they open (``core.safe_round._make_way``)."""
        if decision.walled:
            self._walled_until = k + WALLED_ROUNDS

    def _walled(self, k: int) -> bool:
        """Does this robot's PLAN of round k say it is walled in?"""
        return k < self._walled_until and self._gap > self.config.goal_tolerance

    def _reaches_goal(self, k: int, access: int | None) -> bool:
        """Is the goal within the reach of ``access`` where its newest plan
        ends (True without an access robot: nothing holds this one)?"""
        if access is None:
            return True
        traj = self._newest(access, k)
        return traj is not None and self._within_reach(access, traj.end_position)

    def _within_reach(self, j: int, at: np.ndarray) -> bool:
        """Would robot j, at ``at``, have this robot's goal within the reach a
        plan uses near a resting robot (and the arrival tolerance)?"""
        reach = min(self.agent.spec.params.comm_range,
                    self.team[j].spec.params.comm_range) - Problem.range_margin_rest
        goal = np.asarray(self.agent.spec.goal, float)
        return float(np.hypot(*(goal - at))) <= reach + self.config.goal_tolerance

    def _stalled(self, access: int | None) -> bool:
        """Not at the goal, and no nearer it for STALLED_ROUNDS rounds; or at
        the goal below an access robot that says it is stalled. The flag then
        runs down a chain of arrived robots: each one prefers a relay
        (``_options``), so the one above it can take it as a deeper relay, and
        so on up to the stalled robot (docs/safety.md, Liveness)."""
        at_goal = self._gap <= self.config.goal_tolerance
        if not at_goal:
            return self._no_progress()
        return access is not None and bool(self.stalled_of.get(access))

    def _options(self, access: int) -> list[int]:
        """The robots to stay near, in order of preference: the access robot,
        then the relays; but a robot at its goal whose access robot says it
        is stalled prefers a relay, which leaves it free to be a deeper
        relay of that robot (``_relays``)."""
        relays = self._relays(access)
        if relays and self._gap <= self.config.goal_tolerance and self.stalled_of.get(access):
            return relays + [access]
        return [access] + relays

    def _relays(self, access: int | None) -> list[int]:
        r = self.agent.router
        if self.algorithm != "adaptive" or access is None or not r.connected or \
                self.cfg.handover <= 0:
            return []
        me = self.agent.id

        def not_below(m) -> bool:
            # only for a stalled robot (STALLED_ROUNDS without getting nearer its
            # goal): a relay one layer deeper that rests and whose plan stays near
            # a robot other than this one, itself not staying near this one, so
            # neither a child of this robot nor a grandchild
            if not self._no_progress():
                return False
            j = self._index_of[m]
            near = self.near_of.get(j)
            return (near is not None and near != me
                    and self.near_of.get(self._index_of[near]) != me and self._rests_now(j))

        def allowed(j) -> bool:
            # two robots that stay near each other would both leave their parent
            return j != access and self.near_of.get(j) != me
        return handover_candidates(self.agent, self._index_of, self.cfg.handover, allowed,
                                   not_below)

    def _rests_now(self, j: int) -> bool:
        """Robot j's newest plan heard rests from now on."""
        newest = self.plans.get(j, {}).get(self.latest.get(j))
        return newest is not None and not moves_after(newest, self.env.now)

    def _search(self, k: int, access: int | None) -> np.ndarray:
        """Where this round makes for: the goal, or under ``planner.search`` a
        point along the edge of the access robot's reach. A robot searches
        when it has come no nearer its goal for SEARCH_AFTER rounds, its
        access robot rests, the goal lies beyond that robot's reach, and no
        relay it could hand over to reaches the goal: then the range
        constraint holds it at the point of the edge nearest the goal, and
        the relay it needs may be just out of radio range along that edge
        (``core.safe_round.search_turn``; docs/safety.md)."""
        goal = np.asarray(self.agent.spec.goal, float)
        searching, self._searching = self._searching, None
        if not self.cfg.search or self.algorithm != "adaptive" or access is None or \
                k - self._closest[1] < SEARCH_AFTER or self._gap <= self.config.goal_tolerance:
            return goal
        traj = self._newest(access, k)
        if traj is None or moves_after(traj, self.env.now):
            return goal
        pivot = traj.end_position
        if self._within_reach(access, pivot):
            return goal  # the reach does not hold it: something else does
        for j in self._relays(access):
            info = self.agent.neighbours.get(self.team[j].id)
            if info is not None and info.position is not None and \
                    self._within_reach(access, np.asarray(info.position)):
                return goal  # a relay that reaches the goal: hand over to it
        # a sweep about another access robot starts again from one side
        self._searching = searching if searching and searching[0] == access else (access, k)
        return search_goal(goal, pivot, search_turn(k - self._searching[1]))

    def _newest(self, j: int, k: int) -> Trajectory | None:
        """Robot j's plan of round k if heard, else its newest older one."""
        rounds = self.plans.get(j)
        if not rounds:
            return None
        if k in rounds:
            return rounds[k]
        older = [r for r in rounds if r < k]
        return rounds[max(older)] if older else None

    def _round(self, k: int):
        agent, env = self.agent, self.env
        me = agent.index
        # the round's own schedule on the robot's clock, not when the process
        # ran: the same instant in simulation, earlier in live mode, where the
        # loop may be late; commit instants then stay on the plans' knots
        t_start = agent.clock.sim_time(k * self.time.Tc)
        self.round_k = k
        self._round_seq = max(agent.announced_at, default=None)  # the beacon this round ranks on
        own = agent.kinematics.trajectory[me]
        last = self._last_plan
        mid = Plan(agent.id, k - 1, own, near=self._own_near,  # holds: said with the first copy
                   stalled=last is not None and last.stalled,
                   revised=last is not None and last.round == k - 1 and last.revised,
                   goal=self._goal, walled=last is not None and last.walled)
        agent.send(mid)  # the mid copy
        self._mid = mid
        if self._last_plan is None or self._last_plan.round < k - 1:
            self._last_plan = mid
        t_commit = agent.clock.sim_time(k * self.time.Tc + self.commit_offset)
        deadline = t_commit - max(self.cfg.compute_time, self.reserve)
        earliest = min(t_start + self.delay_bound + AFTER_DELIVERY, deadline)
        self._positions[k] = (own.state(earliest)[0], own.state(t_commit)[0])
        for old in [r for r in self._positions if r < k - 4 * self.cfg.frozen_after]:
            del self._positions[old]
        self._relay_silent(k, t_start, t_commit)  # with the mid copy: it comes as early
        if earliest > env.now:
            yield env.timeout(earliest - env.now)
        if agent.alive:
            self._relay_unheard(k, t_start, own)
        waited = 0
        waited_for = []
        while True:  # the routing view may change while it waits: wait for the new one
            access = self._access()
            if access is None or not self._plans_before_me(access) or \
                    k in self.plans.get(access, {}) or deadline <= env.now:
                break
            waited = 1
            if access not in waited_for:
                waited_for.append(access)
            event = env.event()
            self._waiting = (k, access, event)
            yield env.any_of([event, env.timeout(deadline - env.now)])
            self._waiting = None
            if not agent.alive:
                return
        if not agent.alive:
            return
        missing = int(access is not None and waited and k not in self.plans.get(access, {}))
        gap = float(np.hypot(*(own.state(t_commit)[0] - np.asarray(agent.spec.goal, float))))
        if gap < self._closest[0] - STALL_PROGRESS:
            self._closest = (gap, k)
        self._gap = gap
        inputs = self._inputs(k, t_start, t_commit, access, self._search(k, access),
                              self._detour(k, access))
        started = time.perf_counter()
        decision = decide(inputs)
        self._lane = decision.lane  # never less than it was (_lane)
        self._note_walled(k, decision)
        seconds = time.perf_counter() - started
        if self.cfg.compute_time > 0:
            yield env.timeout(self.cfg.compute_time)
            if not agent.alive:
                return
        # live mode: a decision ready after the commit instant comes too late
        # to switch to; the committed trajectory stays, and that is its plan
        overrun = int(env.now > t_commit)
        if overrun:
            decision = RoundDecision("kept", agent.kinematics.trajectory[me],
                                     avoided=decision.avoided, solves=decision.solves)
        window = _Window(k, frozenset(nb.index for nb in inputs.neighbours
                                      if nb.previous is not None),
                         t_start, t_commit, access, decision, own, self._own_near, seconds,
                         inputs.goal, inputs.detour)
        self._own_near = self._near_after(decision, agent.kinematics.trajectory[me],
                                          self._own_near)
        plan = Plan(agent.id, k, decision.trajectory, near=self._own_near,
                    holds=self._holds(inputs), stalled=self._stalled(access), goal=self._goal,
                    walled=self._walled(k))
        self._last_plan = plan
        self._send(plan, self.cfg.plan_copies)
        self._window = window
        for j in sorted(self.plans):  # sent on while it decided
            if k - 1 in self.plans[j] and j not in window.held:
                self._fresh(j, k - 1)
                break
        if t_commit > env.now:
            yield env.timeout(t_commit - env.now)
        self._window = None
        decision, seconds = window.decision, window.seconds
        if not agent.alive and agent.crash_mode != "coast":
            return
        # announced is committed: a robot that crashed since coasts on this plan
        if decision.trajectory is not agent.kinematics.trajectory[me]:
            agent.kinematics.follow(me, decision.trajectory)
        if not agent.alive:
            return
        self.log.plan(me, k, decision.trajectory)
        self.log.record(me, k, t_start, t_commit, decision.status, waited, missing, seconds,
                        decision.solves, decision.slack, len(decision.avoided),
                        int(decision.near is not None), overrun,
                        (tuple(waited_for), (access,) if missing else (),
                         decision.avoided + decision.frozen,
                         () if decision.near is None else (decision.near,)))

    def _near_after(self, decision: RoundDecision, committed: Trajectory, before):
        """Whom the robot's PLANs say it stays near after ``decision``: a kept
        trajectory keeps its partner; a new plan, or a rest (which keeps the
        trajectory but chose its partner), names its own."""
        if decision.trajectory is committed and decision.status != "rest":
            return before
        return None if decision.near is None else self.team[decision.near].id

    def _holds(self, inputs: RoundInputs) -> tuple:
        """The robots whose previous plans the decision used, heard from
        them (PLAN.holds): one held only as sent on is still answered."""
        return tuple(self.team[nb.index].id for nb in inputs.neighbours
                     if nb.previous is not None
                     and self._relayed_round.get(nb.index) != inputs.round - 1)

    def _heard_since(self, j: int, k: int, t_start: float) -> bool:
        """Robot j was in radio range lately although every copy of its
        round-(k - 1) plan failed to come: its round-k PLAN came (sent after
        the missing mid copy), or one of its beacons or SYNCs came less than
        RECENT_BEACON rounds before this round began. Then "not heard" does
        not mean "out of range" (docs/safety.md, loss)."""
        if self.latest.get(j, -1) >= k:
            return True
        recent = t_start - RECENT_BEACON * self.time.Tc
        if self._sync_heard_at.get(j, -np.inf) >= recent:
            return True
        info = self.agent.neighbours.get(self.team[j].id)
        return info is not None and info.heard_at >= recent

    def _should_have_heard(self, j: int, latest: Trajectory, missed: int, t_commit: float,
                           k: int) -> bool:
        """Robot j followed ``latest`` until the commit instant of round
        ``missed``, so where it was while it sent that round's PLAN is known
        exactly; had it been in range all that while, the PLAN would have
        come (under the model's radio: it has crashed)."""
        window = self._positions.get(missed)
        if window is None:
            return False
        shift = (k - missed) * self.time.Tc
        t_early = t_commit - shift - (self.commit_offset - min(self.delay_bound,
                                                                self.commit_offset))
        reach = min(self.agent.spec.params.comm_range, self.team[j].spec.params.comm_range)
        for t, here in zip((t_early, t_commit - shift), window):
            q = latest.state(t)[0]
            if float(np.hypot(*(q - here))) > reach - 1e-6:
                return False
        return True

    def _mid_copy_due(self, j: int, latest: Trajectory, latest_round: int, t_start: float,
                      t_commit: float, k: int) -> bool:
        """Robot j was surely in radio range when it sent its mid copy of
        round k - 1 at its t_k, so under the model's radio that copy would
        have come. j followed ``latest`` until the commit instant of round
        ``latest_round`` + 1; every plan since started in the state it had
        there, and keeps within a_max, so at t_k it lies within a_max dt^2
        (dt since that instant, at most 2 u_max dt) of where ``latest`` has
        it, clock skew included. Under loss the copy was lost: "not heard"
        does not mean "out of range" (docs/safety.md, loss). Without faults
        the copy comes whenever this holds, so such a run never asks."""
        if self.env.now < t_start + self.skew + self.delay_bound:
            return False  # the copy may still be on its way
        other, mine = self.team[j].spec.params, self.agent.spec.params
        followed_until = t_commit - (k - latest_round - 1) * self.time.Tc - self.skew
        dt = max(t_start + self.skew - followed_until, 0.0)
        spread = min(other.max_accel * dt * dt, 2 * other.max_speed * dt) \
            + (mine.max_speed + other.max_speed) * self.skew
        own = self.agent.kinematics.trajectory[self.agent.index]
        (x, y), (x0, y0) = latest.position(t_start), own.position(t_start)
        reach = min(mine.comm_range, other.comm_range)
        return float(np.hypot(x - x0, y - y0)) + spread <= reach - 1e-6

    def _taken_for_crashed(self, j: int, latest_round: int, k: int, expected: bool) -> bool:
        """Should robot j, whose plan of round k - 1 is missing, have been
        heard? ``expected`` says so from this round's signs. A robot taken for
        crashed (expected, and silent for ``frozen_after`` rounds) is taken so
        until a newer plan of it comes: it may lie within radio range without
        a sound after every other sign is gone (its relays' word, this
        robot's own positions of then), and a silent robot is never harmless
        (docs/safety.md, Crash)."""
        if expected:
            if k - 1 - latest_round >= self.cfg.frozen_after:
                self._crashed[j] = latest_round
            return True
        return self._crashed.get(j) == latest_round

    def _inputs(self, k: int, t_start: float, t_commit: float,
                access: int | None, aim: np.ndarray, detour: bool = False) -> RoundInputs:
        agent = self.agent
        me = agent.index
        params = agent.spec.params
        own = agent.kinematics.trajectory[me]
        p, v, _ = agent.kinematics.state()
        sensed = set(self._sensed(me).tolist())
        # a robot heard lately only by its beacons or SYNCs (every copy of its plans
        # lost) is a neighbour too: it is near, and its plan is missing
        recent = t_start - RECENT_BEACON * self.time.Tc
        beaconed = {self._index_of[rid] for rid, info in agent.neighbours.items()
                    if info.heard_at >= recent}
        beaconed.update(j for j, at in self._sync_heard_at.items() if at >= recent)
        neighbours = []
        for j in set(self.plans) | sensed | beaconed:
            if j == me:
                continue
            other = self.team[j].spec.params
            rounds = self.plans.get(j, {})
            previous = rounds.get(k - 1)
            latest_round = self.latest.get(j)
            latest = rounds.get(latest_round) if latest_round is not None else None
            # a previous plan held only as sent on (its mid copy did not come
            # here either) adds its lines where nothing shows the robot near;
            # where something does, the robot is one whose plan is missing
            # (blocked, as without it): the relay never frees a robot
            relayed = previous is not None and self._relayed_round.get(j) == k - 1
            missing = previous is None or relayed
            expected = j in sensed
            if not expected and missing:
                expected = self._heard_since(j, k, t_start)
            if not expected and latest is not None and missing:
                expected = self._should_have_heard(j, latest, latest_round + 1, t_commit, k) \
                    or self._mid_copy_due(j, latest, latest_round, t_start, t_commit, k)
            relayed_silent = False
            if not expected and latest is not None and missing:
                # a neighbour of it says it fell silent where it should have been
                # heard (its relay came this round or the last)
                expected = relayed_silent = self.silent.get(j, -np.inf) >= t_start - self.time.Tc
            if missing and latest is not None:
                expected = self._taken_for_crashed(j, latest_round, k, expected)
            if relayed and expected:
                previous = None
            neighbours.append(Neighbour(
                j, other.radius, other.comm_range, previous, latest, latest_round, expected,
                (p[j].copy(), v[j].copy()) if j in sensed else None,
                previous is None or self._plans_before_me(j),  # read only with a plan
                other.max_speed, other.max_accel, relayed_silent, self.goal_of.get(j),
                self.walled_of.get(j, False)))
        near = []
        relayed_from = agent.router.known_relays()  # a relay deeper than this robot: _relays
        if access is not None:
            for j in self._options(access):
                traj = self._newest(j, k)
                if traj is None and j in sensed:
                    traj = resting(p[j], t_commit)
                if traj is not None:
                    reach = min(params.comm_range, self.team[j].spec.params.comm_range)
                    # it may be about to leave that plan; a deeper relay plans
                    # after this robot (its plan never comes in time) and rests
                    deeper = j != access and \
                        relayed_from.get(self.team[j].id, -1) > agent.router.layer
                    if k not in self.plans.get(j, {}) and traj.t_end > t_commit and not deeper:
                        reach -= STALE_REACH
                    near.append((j, traj, reach))
        return RoundInputs(me, k, t_commit, own, aim,
                           params.radius, params.max_speed, params.max_accel,
                           tuple(sorted(neighbours, key=lambda nb: nb.index)), tuple(near),
                           self.config, np.asarray(agent.spec.start, float), self._lane,
                           detour)


@dataclass
class _Window:
    """A round between its decision and its commit instant, when a plan sent
    on late may still revise the decision (``SafeRoundPlanner._revise``)."""
    k: int
    held: frozenset          # the neighbours whose round-(k - 1) plan the decision used
    t_start: float
    t_commit: float
    access: int | None
    decision: RoundDecision
    committed: Trajectory    # the trajectory followed until the commit instant
    own_near: object         # whom it stays near, before this round's decision
    seconds: float           # solve time, revisions included
    aim: np.ndarray          # what the round makes for: the goal, or a search's point
    detour: bool = False     # the round aimed along a way round robots at rest (_detour)
    revising: bool = False


def _crosses(traj: Trajectory, line, radius: float, t_from: float) -> bool:
    """``traj`` leaves its side of ``line`` (n . x >= c + radius) somewhere
    after ``t_from``, checked at 33 instants of the line's interval (after
    its end the trajectory rests at its end position)."""
    lo = max(line.t0, t_from, traj.t_start)
    hi = line.t1 if np.isfinite(line.t1) else max(lo, traj.t_end)
    ts = np.linspace(lo, hi, 33) if hi > lo else np.array([lo])
    x = traj.positions(np.minimum(ts, traj.t_end))
    tau = ts - line.t0
    c = line.split[0] + tau * (line.split[1] + tau * (line.split[2] + tau * line.split[3]))
    side = x[:, 0] * line.normal[0] + x[:, 1] * line.normal[1]  # no BLAS: the same bits anywhere
    return bool(np.any(side < c + radius - 1e-9))


def _same(a: Trajectory, b: Trajectory) -> bool:
    return a is b or (np.array_equal(a.breaks, b.breaks) and np.array_equal(a.coefs, b.coefs))
