"""Algorithm 4 for one robot: Tc-periodic planning rounds over the radio.

At each round k (local time k·Tc) the robot

1. ranks itself against the robots its sensors detect, using the layer and
   neighbour count each announced in its latest beacon (Algorithm 3): the
   ones ranked before it form C_n,col; C_n,com is its access robot under
   `adaptive` (after missed updates, the last one, while it still beacons
   from a layer), the access robot of the first routing round under
   `fixed-topology`, and nothing under `collision-only`;
2. waits for the PLAN of round k of every robot in C_n,col ∪ C_n,com, at
   most ``wait_fraction`` · Tc; a predecessor still missing then is planned
   against with the latest prediction known of it (a stale round);
3. after ``compute_time``, solves P_n from its state at that moment on its
   current trajectory, follows the new plan from then on and broadcasts it.
   If no plan keeps the robot in range of its access robot, it solves the
   relaxed problem (the range as a steep penalty, everything else hard) and
   follows that (a *relaxed* round): a robot whose parent swerves away stays
   as close as it can instead of drifting off. If even that fails, the round
   has failed: the robot keeps its current trajectory (the tail of the
   previous plan, then braking at a_max) and broadcasts that as its
   prediction, unless that tail now violates the constraints more than the
   least-violating plan just found or than braking to a halt at once: it
   then follows the better of those two (a *fallback* or a *braking*
   round).

Handover (`adaptive` only). With hard constraints and first-arrival routing
a robot tied to its access robot can never leave that robot's range, so the
routing could never move it to another relay, and a robot whose goal lies
out of its access robot's reach would be stuck for good. So a robot also
solves P_n with the communication constraint to each other robot that
relayed the current routing update to it from a layer no deeper than its own
(so not one of its descendants: that relay has its own chain to the leader),
and follows the best of these plans. When that plan takes it out of its
access robot's range, the next routing round finds it through the new relay
and Access changes accordingly (Algorithm 2, unchanged).

Sensed robots that have not beaconed for two beacon periods (a crashed
robot, say) are avoided as obstacles where the sensors see them, and never
waited for. So is, with its latest prediction, a sensed robot ranked after
this one that reported finding no feasible plan within the last Tp / Tc
rounds: Algorithm 3 alone lets a higher-priority robot drive into a
lower-priority one that is squeezed and cannot get away in time. Every
installed plan ends with a braking segment, so a robot whose plans stop
coming stops safely; its prediction (what it broadcasts) includes that
segment. A sensed robot seen more than OFF_PLAN from its latest plan (one
that crashed and is braking, before its beacons have gone stale) is
predicted to brake from its sensed position and velocity instead.

Robots ranked after this one (and not in distress) are not constraints; with
``planner.courtesy_weight`` above 0 the cost keeps a soft berth from their
predictions (see ``core.planner``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import simpy

from ..core.messages import Plan
from ..core.motion import braking_trajectory
from ..core.ordering import Rank, collision_conflicts, communication_conflicts
from ..core.planner import Problem, check, solve
from ..core.trajectory import Trajectory, resting, then
from ..trace import RoundLog

OFF_PLAN = 0.05  # m; a sensed robot this far from its latest plan is not following it
OFF_STALE_PLAN = 0.01  # m; the same when its plan of this round has not come


def handover_candidates(agent, index_of: dict, limit: int, allowed=lambda j: True,
                        deeper=lambda m: False) -> list[int]:
    """Robots that relayed the current routing update to ``agent`` from a
    layer no deeper than its own (so not its descendants), those whose last
    beaconed position is nearest its goal first, then, in the places left,
    those from one layer deeper that ``deeper`` says are not descendants
    either: at most ``limit``."""
    r = agent.router
    goal = np.asarray(agent.spec.goal)

    def distance_to_goal(m):
        info = agent.neighbours.get(m)
        return np.inf if info is None or info.position is None else float(
            np.hypot(*(np.asarray(info.position) - goal)))

    relays = r.known_relays().items()
    found = sorted((distance_to_goal(m), index_of[m]) for m, layer in relays
                   if layer <= r.layer and allowed(index_of[m]))
    if len(found) < limit:  # deeper ones only fill the places left
        found += sorted((distance_to_goal(m), index_of[m]) for m, layer in relays
                        if layer == r.layer + 1 and allowed(index_of[m]) and deeper(m))
    return [j for _, j in found[:limit]]


class TreeView:
    """What both planners' shells share about the routing tree: the first
    round's tree under `fixed-topology`, and the layer a robot announces."""

    def freeze_topology(self) -> None:
        """Keep the tree of the first routing round (fixed-topology)."""
        r = self.agent.router
        self.fixed_layer = r.layer
        self.fixed_access = None if r.access is None else self._index_of[r.access]

    def announced_layer(self) -> int:
        if self.algorithm == "fixed-topology" and self.fixed_layer is not None:
            return self.fixed_layer
        return self.agent.router.layer

    def _last_access(self) -> int | None:
        """After missed updates (loss), the last access robot while it still
        beacons from a layer (``planner.last_access``), or from none
        (``planner.last_access_unlinked``: it missed the same update): keep
        staying in its range rather than plan with no range constraint and
        drift off. The routing itself still counts this robot disconnected
        until an update arrives. The last access robots of one update form
        its tree, and a robot's parent holds an update at least as new as
        its own, so last access robots never form a ring (the safe shell may
        keep a relay instead: ``SafeRoundPlanner._partner``)."""
        r = self.agent.router
        if self.cfg.last_access and r.last_access is not None and not r.is_leader:
            info = self.agent.neighbours.get(r.last_access)
            if (info is not None and info.layer is not None
                    and (info.layer < r.n or self.cfg.last_access_unlinked)
                    and self._heard_lately(r.last_access, info)):
                return self._index_of[r.last_access]
        return None

    def _heard_lately(self, robot, info) -> bool:
        """``robot`` (``info``: its entry in the neighbour table) was heard
        within the last two beacon periods: it is still in radio range."""
        return self.env.now - self._last_heard(robot, info) <= 2 * self.time.beacon_period

    def _last_heard(self, robot, info) -> float:
        """When ``robot`` was last heard: its last beacon."""
        return info.heard_at


class RoundPlanner(TreeView):
    def __init__(self, agent, scenario, sensed, team, log: RoundLog):
        self.agent = agent
        self.env: simpy.Environment = agent.env
        self.algorithm = scenario.algorithm
        self.time = scenario.time
        self.cfg = scenario.planner
        self.team = team          # the RobotAgents, by index: for ids and constants only
        self._sensed = sensed     # index -> indices its sensors detect now
        self.log = log
        self.plans: dict[int, Plan] = {}  # latest PLAN heard from each robot
        self._distress: dict[int, int] = {}  # robot -> last round it reported distress
        self.own: Trajectory | None = None  # own latest prediction
        self.fixed_access: int | None = None
        self.fixed_layer: int | None = None
        self._waiting: tuple | None = None  # (round, pending indices, event)
        self._handover: int | None = None  # the relay the latest plan stays in range of
        self._round_k: int | None = None  # the round being planned
        self._index_of = {a.id: a.index for a in team}

    # --- what the robot announces and knows -----------------------------------

    def _access(self) -> int | None:
        if self.algorithm == "collision-only":
            return None
        if self.algorithm == "fixed-topology":
            return self.fixed_access
        r = self.agent.router
        if r.access is not None and r.connected:
            access = self._index_of[r.access]
            if self._handover is not None and self._handover != access \
                    and self._out_of_reach(access):
                # The latest plan took this robot out of its access robot's
                # range towards another relay; until routing follows, that
                # relay is the one whose plan it can hear and must stay near.
                return self._handover
            return access
        return self._last_access()

    def _out_of_reach(self, j: int) -> bool:
        """Robot j is predicted out of this robot's radio range now."""
        q = self._prediction(j, None)
        if q is None:
            return False
        me = self.agent.index
        here = self.agent.kinematics.trajectory[me].state(self.env.now)[0]
        reach = min(self.agent.spec.params.comm_range, self.team[j].spec.params.comm_range)
        return float(np.hypot(*(q.state(self.env.now)[0] - here))) > reach

    def _relays(self) -> list[int]:
        """Other robots that relayed the current update from no deeper a layer
        (handover candidates, `adaptive` only): at most MAX_HANDOVERS, those
        whose last beaconed position is nearest this robot's goal first."""
        r = self.agent.router
        if self.algorithm != "adaptive" or r.access is None or not r.connected:
            return []
        return sorted(handover_candidates(self.agent, self._index_of, self.cfg.handover))

    def on_plan(self, msg: Plan) -> None:
        j = self._index_of[msg.robot]
        old = self.plans.get(j)
        if old is None or msg.round >= old.round:
            self.plans[j] = msg
        if msg.distress:
            self._distress[j] = max(msg.round, self._distress.get(j, msg.round))
        if self._waiting is not None:
            k, pending, event = self._waiting
            if msg.round == k and j in pending:
                pending.discard(j)
                if not pending and not event.triggered:
                    event.succeed()

    def _prediction(self, j: int, seen_at: np.ndarray | None) -> Trajectory | None:
        """What robot j will do: its latest plan while that covers now (unless
        the sensors see it more than OFF_PLAN off that plan, or OFF_STALE_PLAN
        when its plan of this round has not come: then braking from its
        sensed position and velocity), else standing where it was last seen
        (by the sensors or in its beacon)."""
        plan = self.plans.get(j)
        now = self.env.now
        if plan is not None and plan.trajectory.t_end > now:
            if seen_at is not None:  # sensed: where it is now
                p, v, _ = self.agent.kinematics.trajectory[j].state(now)
                stale = self._round_k is not None and plan.round < self._round_k
                if np.hypot(*(plan.trajectory.state(now)[0] - p)) > (
                        OFF_STALE_PLAN if stale else OFF_PLAN):
                    # Off its plan: it has stopped following plans (a crash,
                    # say). Expect it to brake from where it is.
                    return braking_trajectory(p, v, self.team[j].spec.params.max_accel, now)
            return plan.trajectory
        if seen_at is not None:
            return resting(seen_at, now)
        info = self.agent.neighbours.get(self.team[j].id)
        if info is not None and info.position is not None:
            return resting(info.position, now)
        if plan is not None:
            return resting(plan.trajectory.end_state()[0], now)
        return None

    def _in_distress(self, j: int, k: int) -> bool:
        """Robot j reported no feasible plan within the last horizon's worth
        of rounds (Tp / Tc)."""
        last = self._distress.get(j)
        return last is not None and k - last <= self.time.Tp / self.time.Tc

    # --- the rounds -------------------------------------------------------------

    def start_round(self, k: int) -> None:
        if self.agent.alive:
            self.env.process(self._round(k))

    def _round(self, k: int):
        agent, env = self.agent, self.env
        me = agent.index
        t_start = env.now
        self._round_k = k
        params = agent.spec.params
        sensed = self._sensed(me)
        positions = agent.kinematics.positions()
        fresh = 2 * self.time.beacon_period
        ranks, obstacles = {}, []
        for j in sensed.tolist():
            info = agent.neighbours.get(self.team[j].id)
            if info is not None and t_start - info.heard_at <= fresh and info.layer is not None:
                ranks[j] = Rank.of(self.team[j].id, info.layer, info.neighbours)
            else:
                obstacles.append(j)
        me_rank = Rank.of(agent.id, *agent.announced)
        col = collision_conflicts(me_rank, ranks)
        # robots ranked after this one that found no feasible plan lately:
        # kept clear of too (their latest prediction), never waited for
        distressed = [j for j in ranks if j not in col and self._in_distress(j, k)
                      ] if self.cfg.distress else []
        com = communication_conflicts(self._access())
        # An access robot that ranks after this one (announced layers lag a
        # routing update by half a period) waits for this robot's plan: it
        # is planned against as predicted, not waited for, or both would wait.
        # Nor is one predicted out of radio range: its plan cannot arrive.
        awaited = set(col) | {j for j in com if (j not in ranks or not me_rank < ranks[j])
                              and not self._out_of_reach(j)}
        pending = {j for j in awaited
                   if self.plans.get(j) is None or self.plans[j].round != k}
        waited = len(pending)
        waited_for = tuple(sorted(pending))
        if pending:
            event = env.event()
            self._waiting = (k, pending, event)
            yield env.any_of([event, env.timeout(self.cfg.wait_fraction * self.time.Tc)])
            self._waiting = None
        missing = len(pending)
        missing_ids = tuple(sorted(pending))
        if not agent.alive:
            return
        avoid, avoided = [], []
        for j in col + obstacles + distressed:
            q = self._prediction(j, positions[j])
            if q is not None:
                avoid.append((q, params.radius + self.team[j].spec.params.radius))
                avoided.append(j)
        courtesy = []  # robots ranked after this one: a soft clearance (module doc)
        courtesy_cost = (self.cfg.courtesy_weight, self.cfg.courtesy_zone)
        for j in ranks if courtesy_cost[0] > 0 else ():
            if j in col or j in distressed:
                continue
            q = self._prediction(j, positions[j])
            if q is not None:
                courtesy.append((q, params.radius + self.team[j].spec.params.radius))
        near_options, near_robots = [], []  # one communication constraint per option
        for j in com + [m for m in self._relays() if m not in com]:
            q = self._prediction(j, positions[j] if j in ranks or j in obstacles else None)
            if q is not None:
                near_options.append(((q, min(params.comm_range,
                                             self.team[j].spec.params.comm_range)),))
                near_robots.append(j)
        if not near_options:
            near_options, near_robots = [()], [None]
        if self.cfg.compute_time > 0:
            yield env.timeout(self.cfg.compute_time)
            if not agent.alive:
                return
        t_ready = env.now
        current = agent.kinematics.trajectory[me]
        p, v, a = current.state(t_ready)
        # a robot setting off from rest may pick its first acceleration freely
        from_rest = self.own is None and not np.any(v) and not np.any(a)
        cfg = self.cfg
        base = Problem(t_ready, p, v, a, np.asarray(agent.spec.goal), self.time.Tp,
                       cfg.knots, params.max_speed, params.max_accel, avoid=tuple(avoid),
                       stay_near=near_options[0], courtesy=tuple(courtesy),
                       courtesy_cost=courtesy_cost, free_acceleration=from_rest and cfg.free_start,
                       progress_weight=cfg.progress_weight,
                       terminal_weights=(cfg.terminal_weight, cfg.terminal_weight / 10),
                       lookahead=(2.0, cfg.lookahead_weight, 0.3), sidestep=cfg.sidestep)
        found = [solve(dataclasses.replace(base, stay_near=near), warm=self.own)
                 for near in near_options]
        best = min(range(len(found)), key=lambda i: (not found[i].ok, found[i].cost))
        sol = found[best]  # the best feasible plan
        # a plan that stays near a relay other than the access robot: a handover
        self._handover = near_robots[best] if sol.ok and near_robots[best] not in com else None
        status = "ok" if sol.ok else "failed"
        if not sol.ok and near_options[0] and cfg.relaxed:
            # No plan keeps the robot in range: stay as close as the hard
            # constraints allow instead of drifting off on the old plan.
            relaxed = solve(dataclasses.replace(base, soft_near=True), warm=self.own)
            found.append(relaxed)
            if relaxed.ok:
                sol, status = relaxed, "relaxed"
        sol = dataclasses.replace(sol, seconds=sum(s.seconds for s in found),
                                  iterations=sum(s.iterations for s in found))
        if status == "failed":
            # Keep the tail of the previous plan (robots ranked before this
            # one planned around it), unless it has become worse than the
            # least-violating plan just found or than braking at once.
            # Collisions weigh before range and limits: a plan that runs
            # into a neighbour is never preferred to one that loses range.
            judge = base  # check() reads the constraints only, never the cost terms
            safety = dataclasses.replace(judge, stay_near=())

            def badness(traj):
                return (max(0.0, check(safety, traj) - judge.tolerance), check(judge, traj))

            stop = braking_trajectory(p, v, params.max_accel, t_ready)
            kept, found_best, stopped = badness(current), badness(sol.trajectory), badness(stop)
            if min(found_best, stopped) < kept:
                status = "fallback" if found_best <= stopped else "braking"
        if status == "braking":
            agent.kinematics.follow(me, stop)
            self.own = stop
        if sol.ok or status == "fallback":
            self.own = sol.trajectory
            end_p, end_v, _ = sol.trajectory.end_state_moving()
            agent.kinematics.follow(me, then(sol.trajectory, braking_trajectory(
                end_p, end_v, params.max_accel, sol.trajectory.t_end)))
        # what this robot will do if it plans no more: the plan and its
        # braking tail, so that others plan around the tail too
        prediction = agent.kinematics.trajectory[me]
        plan = Plan(agent.id, k, prediction,
                    distress=cfg.distress and status in ("fallback", "braking", "failed"))
        agent.send(plan)
        for copy in range(1, self.cfg.plan_copies):
            env.timeout(copy * self.cfg.copy_gap).callbacks.append(
                lambda _, plan=plan: agent.send(plan))
        self.log.plan(me, k, prediction)
        near_ids = (near_robots[best],) if near_robots[best] is not None else ()
        self.log.record(me, k, t_start, t_ready, status, waited, missing, sol.seconds,
                        sol.iterations, sol.violation, len(avoid), len(near_options[0]),
                        ids=(waited_for, missing_ids, tuple(avoided), near_ids))
