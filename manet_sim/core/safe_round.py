"""One planning round of the `safe` profile, as a pure function.

``decide(RoundInputs) -> RoundDecision``: no clock, no radio, no SimPy. The
world (``world/planning.py``) or a live shell gathers the inputs, calls it,
installs the trajectory it returns at the round's commit instant and
broadcasts it. The argument for why no two robots ever touch is in
``docs/safety.md``; in short:

* every committed trajectory ends at rest and stays within ``leash`` of its
  start;
* in round k a robot may switch only to a plan that lies on its side of the
  separating lines it computes with each neighbour from the two committed
  trajectories of round k - 1, which both robots hold (``core.separation``);
* a robot that lacks a neighbour's round-(k - 1) trajectory although that
  neighbour should have been heard (it was predicted in radio range, or is
  sensed) keeps its own committed trajectory (``blocked``);
* a neighbour silent for ``frozen_after`` rounds while it should be heard
  has crashed (under the model's radio) and follows its last committed
  trajectory to rest (``coast``): it is kept clear of by the same lines;
* a robot at rest at its goal, whose committed trajectory keeps it in reach
  of the robot it must stay near, keeps that trajectory without solving
  (``rest``): keeping it is the fallback every round may take.

The routing view enters only through ``near`` (stay within radio reach of
the access robot or a relay): connectivity, not safety.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .corridor import (SIDES, Problem, Solution, furthest, holds_at_rest, moves_after, solve,
                       solve_each)
from .detour import in_sight, way_round
from .memo import IdentityMemo
from .motion import braking_trajectory
from .separation import canonical, canonical_request, prefetch
from .trajectory import Trajectory, resting

Status = Literal["ok", "relaxed", "braking", "kept", "blocked", "rest"]
RELAY_GAIN = 1e-3  # m^2 of cost a relay must save over the access robot
LANE_GAP = 0.3      # m beyond R_i + R_j: two straight runs that come this close meet
LANE_MEETINGS = 3   # neighbours whose straight runs meet this robot's before it takes a lane
LANE_STEPS = 4      # the lane's offset is planner.lane / LANE_STEPS per such neighbour
LANE_AHEAD = 1.5    # m: the point of the lane aimed at lies this far on along the way
LANE_FADE = 0.3     # share of the way over which the offset grows (and, at the end, shrinks)
LANE_END = 0.5      # m: within this of the end of its way a robot makes for its goal
THRESHOLD = 1e-3  # m beyond R_i + R_j that two committed trajectories must keep for a line
REST = 2e-3       # m: a committed trajectory that stays this close to the goal rests there
REST_SHARE = 0.1  # ... or within this share of goal_tolerance, if that is less (_rests)
DETOUR_GAP = 0.05   # m beyond R_i + R_j that a detour's way keeps from a robot at rest
DETOUR_AHEAD = 1.0  # m: a detour aims at the point of its way this far on
WALLED = "walled"   # _detour's answer where the robots at rest leave no way to the goal
MAKE_WAY = 2.0      # a robot near one walled in steps back until this many of that
#                     robot's radii (and DETOUR_GAP) lie between their discs (_make_way)


@dataclass(frozen=True)
class SafeConfig:
    horizon: float
    knots: int
    leash: float          # m; see docs/safety.md
    margin: float = 1e-3  # m kept from every line (at least THRESHOLD / 2)
    progress: float = 0.5
    relaxed: bool = True  # a plan that cannot stay in range may stay as close as it can
    relax_fade: float = 1.0  # share of its slack a relaxed plan's end may stray (1: all)
    right_hand: float = 0.3  # pull to the right when a neighbour blocks the way (0: off)
    frozen_after: int = 4    # rounds of silence before a neighbour counts as crashed
    carrot: float = 3.0      # m; the cost aims at most this far along the way to the goal
    yield_gap: float = 0.3   # m; a robot ranked after a neighbour this close to it gives way
    round_period: float = 0.5  # s, Tc
    goal_tolerance: float = 0.05  # m: arrived within this of the goal
    keep_reach: bool = True  # an arrived robot may keep a link near the reach (corridor)
    lane: float = 0.0        # m; the most a robot's lane moves right of its way (0: off; _lane)
    follow_share: float = 0.0  # extra share of a line's slack for the robot behind (separation)


@dataclass(frozen=True)
class Neighbour:
    """What this robot holds of one teammate."""

    index: int
    radius: float
    comm_range: float
    previous: Trajectory | None   # its committed trajectory of round k - 1, if heard
    latest: Trajectory | None     # the newest one heard (any round), if any
    latest_round: int | None
    expected: bool                # it should have been heard this round (in range or sensed)
    sensed: tuple | None = None   # (position, velocity) if the sensors see it
    before_me: bool = True        # it plans first by Algorithm 3, as far as this robot knows
    #                               (read only when ``previous`` is known)
    max_speed: float = 1.0
    max_accel: float = 1.0
    relayed_silent: bool = False  # expected only because a neighbour of it relayed its plan
    #                               (it fell silent where that neighbour should hear it)
    goal: tuple | None = None     # (x, y) where it is going, if its PLANs say (planner.lane)
    walled: bool = False          # its PLANs say robots at rest wall it in (planner.detour)


@dataclass(frozen=True)
class RoundInputs:
    me: int
    round: int
    t_commit: float
    committed: Trajectory         # own committed trajectory (round k - 1)
    goal: np.ndarray
    radius: float
    max_speed: float
    max_accel: float
    neighbours: tuple[Neighbour, ...]
    near: tuple = ()              # ((robot, Trajectory, reach), ...): options, the preferred first
    config: SafeConfig | None = None
    start: np.ndarray | None = None  # where the robot set out from (its lane's first point)
    lane: float = 0.0             # m; the lane's offset of earlier rounds (it never shrinks)
    detour: bool = False          # aim along the way round robots at rest (planner.detour)


@dataclass(frozen=True)
class RoundDecision:
    status: Status
    trajectory: Trajectory        # what to follow from t_commit (the committed one when kept)
    near: int | None = None       # the robot the plan stays in range of
    avoided: tuple = ()           # robots with a separating line
    frozen: tuple = ()            # robots taken as crashed
    blocked_by: tuple = ()        # robots whose missing plan kept this one
    unseparable: tuple = ()       # robots too close to draw a line (kept)
    solves: int = 0
    slack: float = 0.0
    rows: int = 0
    lane: float = 0.0             # m; the lane's offset this round (the next round's ``lane``)
    walled: bool = False          # on a detour, no way round the robots at rest was found


def _silent(inp: RoundInputs, nb: Neighbour) -> int | None:
    """Rounds since ``nb``'s newest plan heard, before this one (None if none)."""
    return inp.round - 1 - nb.latest_round if nb.latest_round is not None else None


def _could_meet(own_start: np.ndarray, leash: float, other: Trajectory, t: float,
                reach: float) -> bool:
    """Can a plan within ``leash`` of ``own_start`` come within ``reach`` of
    ``other`` from t on, or of any plan the other robot may switch to next
    (which starts on ``other`` one round later and keeps within the leash)?"""
    p, centre, spread = _SAMPLES.get((other,), (t,), lambda: _samples(other, t))
    # the sample grid can miss the closest point by at most u * dt; be generous
    limit = 2 * leash + reach + 0.5
    # the samples lie within ``spread`` of ``centre``: most answers need no more
    off = float(np.hypot(own_start[0] - centre[0], own_start[1] - centre[1]))
    if off - spread > limit + 1e-6:
        return False
    if off + spread < limit - 1e-6:
        return True
    d = np.hypot(p[:, 0] - own_start[0], p[:, 1] - own_start[1]).min()
    return bool(d <= limit)


_SAMPLES = IdentityMemo()


def _samples(other: Trajectory, t: float) -> tuple[np.ndarray, np.ndarray, float]:
    """24 positions of ``other`` from t to its end, and a disc that holds
    them (``core.memo``: every neighbour of that robot asks in a round)."""
    ts = np.concatenate([[t], other.breaks[other.breaks > t], [other.t_end]])
    p = other.positions(np.linspace(ts.min(), max(ts.max(), t), 24))
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    return p, centre, float(np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1]).max())


def decide(inp: RoundInputs) -> RoundDecision:
    cfg = inp.config
    t0 = inp.t_commit
    own = inp.committed
    step = _make_way(inp, t0) if any(nb.walled for nb in inp.neighbours) else None
    if step is None:
        rests, near = _rests(inp)
        if rests:
            return RoundDecision("rest", own, near=near, lane=inp.lane)
    p0, v0, a0 = own.state(t0)
    lane = _lane(inp, p0, t0)
    families, avoided, frozen, blocked, unseparable = [], [], [], [], []
    blocking_ahead = []  # the trajectories kept clear of (_aim looks where they are at t0)
    braking = []  # indices into families of lines between braking trajectories
    clear_of = []  # (neighbour, the trajectory to keep clear of, the list it counts in)
    for nb in inp.neighbours:
        reach = inp.radius + nb.radius
        if nb.previous is not None:
            if _could_meet(p0, cfg.leash, nb.previous, t0, reach):
                clear_of.append((nb, nb.previous, avoided))
            continue
        if not nb.expected:
            continue  # out of radio range: the leash keeps it out of reach (docs/safety.md)
        silent = _silent(inp, nb)
        if nb.latest is not None and silent is not None and silent >= cfg.frozen_after:
            clear_of.append((nb, nb.latest, frozen))
            continue
        if nb.latest is None and nb.sensed is not None and np.hypot(*nb.sensed[1]) == 0.0:
            # never heard, standing: an obstacle
            clear_of.append((nb, resting(nb.sensed[0], t0), frozen))
            continue
        # wherever it went since its last plan, it cannot reach this one; a robot
        # taken for crashed only on a relay's word coasts on that very plan
        if nb.latest is not None and nb.sensed is None and not _could_meet(
                p0, cfg.leash + (0.0 if nb.relayed_silent else
                                 nb.max_speed * cfg.round_period * (silent + 1)),
                nb.latest, t0, reach):
            continue
        blocked.append(nb.index)
    # both robots start the lines at the later of the two plans' starts, so
    # that they cut time the same way whatever their clocks
    asks = [(inp.me, nb.index, own, other, inp.radius, nb.radius,
             max(own.t_start, other.t_start), THRESHOLD, t0, cfg.follow_share)
            for nb, other, _ in clear_of]
    prefetch([canonical_request(*ask) for ask in asks])
    for (nb, other, kind), ask in zip(clear_of, asks):
        found = canonical(*ask)
        if found is None and other is nb.previous:
            found = _braking_lines(inp, nb, other, t0)
            if found is not None:
                braking.append(len(families))
        if found is None:
            unseparable.append(nb.index)
            continue
        families.append(found)
        kind.append(nb.index)
        blocking_ahead.append(other)
    if blocked or unseparable:
        return RoundDecision("blocked", own, avoided=tuple(avoided), frozen=tuple(frozen),
                             blocked_by=tuple(blocked), unseparable=tuple(unseparable),
                             lane=lane)

    walled = False
    if step is not None:
        target, bias = step, np.zeros(2)
    else:
        target, bias, walled = _aim(inp, p0, t0, blocking_ahead, lane)
    arrived = bool(np.hypot(*(p0 - inp.goal)) <= cfg.goal_tolerance)
    base = Problem(t0, p0, v0, a0, target, cfg.horizon, cfg.knots, inp.max_speed, inp.max_accel,
                   inp.radius, leash=cfg.leash, lines=tuple(families), margin=cfg.margin,
                   progress=cfg.progress, bias=bias,
                   keep_reach=cfg.keep_reach and arrived)
    options = [(robot, ((traj, reach),)) for robot, traj, reach in inp.near] or [(None, ())]
    best: tuple[Solution, int | None] | None = None
    # an option whose range rows do not bind is the best there is: the rest go unsolved
    solved = solve_each(base, [near for _, near in options], until_free=True)
    solves = len(solved)
    rows = sum(sol.rows for sol in solved)
    for (robot, _), sol in zip(options, solved):
        # a relay must do better than the access robot by more than a tie: a
        # robot that can stay near its parent does, and leaves itself free
        # to be the relay of a sibling that cannot (PLAN.near)
        if sol.ok and (best is None or sol.cost < best[0].cost - RELAY_GAIN):
            best = (sol, robot)
    if best is not None:
        return RoundDecision("ok", best[0].trajectory, near=best[1], avoided=tuple(avoided),
                             frozen=tuple(frozen), solves=solves, rows=rows, lane=lane,
                             walled=walled)
    if cfg.relaxed and inp.near:
        robot, traj, reach = inp.near[0]
        # an arrived robot keeps to its goal: the fade would pull it off towards
        # the robot it stays near, round after round (planner.relax_fade)
        sol = solve(_with(base, near=((traj, reach),), soft_near=True,
                          soft_fade=1.0 if arrived else cfg.relax_fade))
        solves += 1
        rows += sol.rows
        if sol.ok:
            return RoundDecision("relaxed", sol.trajectory, near=robot, avoided=tuple(avoided),
                                 frozen=tuple(frozen), solves=solves, slack=sol.slack, rows=rows,
                                 lane=lane, walled=walled)
    if braking:
        sol = _least_broken(base, braking)
        solves += 1
        rows += sol.rows
        if sol.ok:
            return RoundDecision("braking", sol.trajectory, avoided=tuple(avoided),
                                 frozen=tuple(frozen), solves=solves, slack=sol.slack, rows=rows,
                                 lane=lane, walled=walled)
    return RoundDecision("kept", own, avoided=tuple(avoided), frozen=tuple(frozen),
                         solves=solves, rows=rows, lane=lane, walled=walled)


def _least_broken(base: Problem, braking: list[int]) -> Solution:
    """Keeping a committed trajectory that crosses another is a collision
    for sure: rather the plan that breaks the lines between braking
    trajectories (``braking``, indices into ``base.lines``) least, with
    every other line kept and no range rows (``_braking_lines``). The
    slack is by how much; best effort, as those lines are."""
    return solve(_with(base, soft_lines=tuple(braking)))


def _braking_lines(inp: RoundInputs, nb: Neighbour, other: Trajectory, t0: float):
    """The lines with ``nb`` when the two committed trajectories come
    closer than R_i + R_j. That happens only outside the model
    (docs/safety.md, loss): a robot that lost every message of the other
    planned as if it were out of range, and now the two trajectories cross.
    Keeping them is then a collision for sure. Both robots hold both, so
    both can draw the same lines, instead, between the two braking
    trajectories from the committed states at t0 (each braking at its own
    ``max_accel``), and each plans on its side of them if it can. None if
    the committed pair keeps R_i + R_j (then keeping it is safe) or the
    braking pair does not. Best effort: no guarantee is claimed."""
    start = max(inp.committed.t_start, other.t_start)
    if canonical(inp.me, nb.index, inp.committed, other, inp.radius, nb.radius, start, 0.0, t0,
                 inp.config.follow_share) is not None:
        return None
    p, v, _ = inp.committed.state(t0)
    q, w, _ = other.state(t0)
    mine = braking_trajectory(p, v, inp.max_accel, t0)
    theirs = braking_trajectory(q, w, nb.max_accel, t0)
    return canonical(inp.me, nb.index, mine, theirs, inp.radius, nb.radius, t0, THRESHOLD, t0,
                     inp.config.follow_share)


def _rests(inp: RoundInputs) -> tuple[bool, int | None]:
    """Is the robot at rest at its goal for good (its committed trajectory
    stays within ``REST`` of it from t_commit on), and would the range rows
    of its first option (``near[0]``, the one a round prefers) let it stay
    there? Then the round's plan would be the committed one near that
    robot, up to a creep of less than ``REST``; so it is kept, and nothing
    is solved. Both tests are bounds over whole pieces
    (``corridor.furthest``), never samples; a robot that fails them plans as
    usual. Keeping the committed trajectory is always safe (docs/safety.md),
    so safety does not rest on this rule. Returns (whether it rests, the
    robot it stays near)."""
    t0 = inp.t_commit
    cfg = inp.config
    rest = rest_within(cfg.goal_tolerance)
    if furthest(inp.committed, t0, inp.goal) > rest:
        return False, None
    if not inp.near:
        return True, None
    robot, traj, reach = inp.near[0]
    # decide grants keep_reach within goal_tolerance of the goal, and a robot
    # that rests is within it (rest_within)
    if holds_at_rest(inp.goal, rest, traj, t0, reach, cfg.keep_reach):
        return True, robot
    return False, None


def rest_within(goal_tolerance: float) -> float:
    """How close to its goal a committed trajectory must stay for the robot
    to rest (``_rests``): ``REST``, or a tenth of ``goal_tolerance`` if that
    is less, so that a resting robot has always arrived."""
    return min(REST, REST_SHARE * goal_tolerance)


def _aim(inp: RoundInputs, p0: np.ndarray, t0: float,
         ahead: list[Trajectory], lane: float = 0.0) -> tuple[np.ndarray, np.ndarray, bool]:
    """Where the cost aims, the right-hand pull, and whether a detour found
    the robot walled in (``_detour``).

    The aim is the goal, or a point at most ``carrot`` along the way to it
    (so that the pull towards the goal does not grow with its distance).
    Tie-breaking rules (docs/safety.md) keep symmetric meetings from ending
    in a stand-off; none touches a constraint, so safety does not depend on
    them:

    * a robot that a neighbour ranked before it (Algorithm 3) comes within
      ``yield_gap`` of, ahead of it or beside it, aims only a little way
      ahead: it gives way, the other passes, and the separating line turns;
    * a robot with a neighbour ahead on its way pulls to its right, so two
      robots meeting head-on both step aside the same way;
    * a robot with a lane (``_lane``) aims, at the same distance, at the
      point of its lane ``LANE_AHEAD`` on along its way;
    * a robot on a detour (``inp.detour``, ``_detour``) aims along its way
      round the robots at rest, at the point in sight at most
      ``DETOUR_AHEAD`` on, gives way only to robots that move, and takes
      neither pull nor lane.
    """
    cfg = inp.config
    where: dict[int, np.ndarray] = {}

    def at_t0(traj: Trajectory) -> np.ndarray:
        found = where.get(id(traj))
        if found is None:
            found = where[id(traj)] = traj.state(t0)[0]
        return found

    goal = np.asarray(inp.goal, float)
    gap = goal - p0
    dist = float(np.hypot(*gap))
    if dist < 1e-9:
        return goal, np.zeros(2), False
    head = gap / dist
    carrot = min(dist, cfg.carrot)
    bias = np.zeros(2)
    found = _detour(inp, p0, goal, t0) if inp.detour else None
    walled = found is WALLED
    way = None
    if found is not None and not walled:
        way, point = found
        head = (point - p0) / float(np.hypot(*(point - p0)))
        carrot = min(float(np.hypot(*np.diff(way, axis=0).T).sum()), cfg.carrot)
    for nb in inp.neighbours:
        traj = nb.previous
        if traj is None or not nb.before_me:
            continue
        if way is not None and not moves_after(traj, t0):
            continue  # the way goes round it: it will not pass
        rel = at_t0(traj) - p0
        d = float(np.hypot(*rel))
        ahead_of_me = float(rel[0] * head[0] + rel[1] * head[1])
        if d - inp.radius - nb.radius < cfg.yield_gap and ahead_of_me > -0.2 * d:
            carrot = min(carrot, 0.2)
    if way is not None:
        return p0 + carrot * head, bias, False  # the way already goes round: no pull, no lane
    if cfg.right_hand > 0:
        for traj in ahead:  # only a neighbour between the robot and its goal is in the way
            rel = at_t0(traj) - p0
            d = float(np.hypot(*rel))
            ahead_of_me = float(rel[0] * head[0] + rel[1] * head[1])
            if 1e-9 < d < min(1.5, dist) and ahead_of_me > 0.5 * d:
                bias = cfg.right_hand * 2 * min(dist, cfg.carrot) * np.array([head[1], -head[0]])
                break
    if lane > 0 and inp.start is not None:
        point = _lane_point(np.asarray(inp.start, float), goal, p0, lane)
        if point is not None:
            way = point - p0
            norm = float(np.hypot(*way))
            if norm > 1e-9:
                return p0 + carrot * way / norm, bias, walled
    return p0 + carrot * head, bias, walled


def _detour(inp: RoundInputs, p0: np.ndarray, goal: np.ndarray,
            t0: float) -> tuple[np.ndarray, np.ndarray] | str | None:
    """The shortest way from p0 to the goal round the neighbours whose
    committed trajectories rest from t0 on (or, for one taken for crashed,
    the last plan it coasts on), each grown by R_i + R_j +
    ``DETOUR_GAP`` (``core.detour``), and the point to aim at: the one
    furthest on along it, at most ``DETOUR_AHEAD``, that p0 sees past
    those robots (``in_sight``), so that the aim does not cut a bend
    through the robot it goes round. None where the straight way is clear;
    ``WALLED`` where there is no way round, even past the bare discs (the
    robots near it then make way, ``_make_way``). A robot wedged between
    robots at rest in a gap too narrow for it then backs out and goes round
    them; only the aim changes, never a constraint (docs/safety.md,
    Liveness)."""
    resting = []
    for nb in inp.neighbours:
        traj = nb.previous
        silent = _silent(inp, nb)
        if traj is None and nb.latest is not None and silent is not None and \
                silent >= inp.config.frozen_after:
            traj = nb.latest  # taken for crashed (decide): it coasts to rest on it
        if traj is not None and not moves_after(traj, t0):
            resting.append((nb.radius, traj.end_position))
    if not resting:
        return None
    bare = np.array([inp.radius + r for r, _ in resting])
    centres = np.array([at for _, at in resting])
    grown = bare + DETOUR_GAP
    way = way_round(p0, goal, centres, grown, bare)
    if way is None:  # the gap closes every way: try the bare discs, the lines keep it safe
        grown = bare
        way = way_round(p0, goal, centres, grown, bare)
    if way is None:
        return WALLED
    if len(way) <= 2:
        return None
    return way, in_sight(way, DETOUR_AHEAD, centres, grown, bare)


def _make_way(inp: RoundInputs, t0: float) -> np.ndarray | None:
    """Where to step to make way for a neighbour walled in (its PLANs say
    so, ``Neighbour.walled``: on its detour the robots at rest leave it no
    way to its goal), or None. A robot that is, at t0, within ``MAKE_WAY``
    of that robot's radii and ``DETOUR_GAP`` beyond R_i + R_j of where that
    robot is then aims straight away from it to that distance (from the
    nearest such robot), instead of at its goal, and does not rest; it
    stays there while the flag lasts. So do the others round it, and the
    gaps between them open. The walled-in robot's next way goes
    through one, and once it is out its flag drops and they go back. Only
    the aim changes, never a constraint (docs/safety.md, Liveness)."""
    p0 = inp.committed.state(t0)[0]
    best = None
    for nb in inp.neighbours:
        if not nb.walled or nb.previous is None:
            continue
        q = nb.previous.state(t0)[0]
        off = p0 - q
        d = float(np.hypot(*off))
        want = inp.radius + nb.radius + MAKE_WAY * nb.radius + DETOUR_GAP
        if d >= want + DETOUR_GAP or d < 1e-9:  # a robot that has stepped back stays
            continue
        if best is None or d < best[0]:
            best = (d, q + want * off / d)
    return None if best is None else best[1]


def _lane(inp: RoundInputs, p0: np.ndarray, t0: float) -> float:
    """The offset of this robot's lane: 0 until the straight runs of at
    least ``LANE_MEETINGS`` neighbours meet its own, then ``planner.lane``
    / ``LANE_STEPS`` per such neighbour, at most ``planner.lane``, and never
    less than in an earlier round (``inp.lane``). Within ``LANE_END`` of its
    goal a robot takes no new lane (it follows none there).

    A straight run goes from where the committed trajectory has the robot
    at t0 to its goal at its top speed (a neighbour's goal is in its PLANs);
    two meet when they come within R_i + R_j + ``LANE_GAP`` at the same
    instant. Several robots that all make for one place (a circle swap, a
    grid flip) then keep right along lanes that pass each other, and form a
    roundabout, where straight ways would meet in a ring at the centre (docs/safety.md).
    A pair that merely crosses keeps its straight way."""
    cap = inp.config.lane
    if cap <= 0:
        return 0.0
    if inp.lane >= cap:
        return inp.lane  # as far right as it goes
    goal = np.asarray(inp.goal, float)
    d0 = float(np.hypot(goal[0] - p0[0], goal[1] - p0[1]))
    if d0 < LANE_END or len(inp.neighbours) < LANE_MEETINGS:
        return inp.lane  # near the end of its way a lane is not followed (_lane_point)
    runs = [(nb, nb.previous if nb.previous is not None else nb.latest)
            for nb in inp.neighbours if nb.goal is not None]
    runs = [(nb, traj) for nb, traj in runs if traj is not None]
    if len(runs) < LANE_MEETINGS:
        return inp.lane
    q0 = np.array([traj.position(t0) for _, traj in runs])              # (K, 2)
    way = np.array([nb.goal for nb, _ in runs], float) - q0
    e0 = np.hypot(way[:, 0], way[:, 1])
    speed = np.array([nb.max_speed for nb, _ in runs])
    reach = np.array([inp.radius + nb.radius + LANE_GAP for nb, _ in runs])
    t_end = max(d0 / inp.max_speed, float((e0 / speed).max()))
    ts = np.linspace(0.0, t_end, 41)
    mine = p0[None, :] + np.minimum(ts * inp.max_speed, d0)[:, None] * ((goal - p0) / d0)
    unit = way / np.where(e0 > 1e-9, e0, 1.0)[:, None]
    along = np.minimum(ts[None, :] * speed[:, None], e0[:, None])         # (K, S)
    gap = q0[:, None, :] + along[:, :, None] * unit[:, None, :] - mine[None, :, :]
    meets = int((np.hypot(gap[..., 0], gap[..., 1]).min(axis=1) < reach).sum())
    if meets < LANE_MEETINGS:
        return inp.lane
    return max(inp.lane, min(cap, cap / LANE_STEPS * meets))


def _lane_point(start: np.ndarray, goal: np.ndarray, p0: np.ndarray,
                offset: float) -> np.ndarray | None:
    """The point ``LANE_AHEAD`` on along the lane from where the robot is:
    the line from its start to its goal, moved ``offset`` to its right over
    the middle of the way and back to it over the first and last
    ``LANE_FADE`` of it; None within ``LANE_END`` of the end (the goal then)."""
    length = float(np.hypot(*(goal - start)))
    if length < 1e-9:
        return None
    u = (goal - start) / length
    s = float((p0[0] - start[0]) * u[0] + (p0[1] - start[1]) * u[1])
    if s > length - LANE_END:
        return None
    s_aim = min(max(s, 0.0) + LANE_AHEAD, length)
    grow = max(min(1.0, s_aim / (LANE_FADE * length), (length - s_aim) / (LANE_FADE * length)),
               0.0)
    return start + s_aim * u + offset * grow * np.array([u[1], -u[0]])


def _with(pb: Problem, **changes) -> Problem:
    import dataclasses
    return dataclasses.replace(pb, **changes)


# planner.search: a robot held at the edge of its access robot's reach,
# short of its goal, sweeps along that edge to find a relay (docs/safety.md,
# Connectivity stalls). It turns its goal about the robot it stays near by
# whole sides of the range polygon, which the polygon (a corner towards the
# goal, corridor._towards) maps onto itself: the robot, held at one corner,
# moves along the polygon's edges to another and never leaves the polygon.
SEARCH_HOLD = 4     # rounds a sweep aims at its corner, plus four per side it turns


def search_turn(rounds: int) -> int:
    """Sides of the range polygon (positive: counter-clockwise) that a search
    turns the goal by after ``rounds`` rounds of it: sweeps of one, two, three
    ... sides, first one way and then the other, each held longer the
    further it goes, up to half the polygon; then from one side again."""
    m = 1
    while True:
        for sign in (1, -1):
            hold = SEARCH_HOLD + 4 * m
            if rounds < hold:
                return sign * m
            rounds -= hold
        m = m % (SIDES // 2) + 1


def search_goal(goal: np.ndarray, pivot: np.ndarray, turn: int) -> np.ndarray:
    """``goal`` turned about ``pivot`` by ``turn`` sides of the range polygon."""
    angle = 2 * np.pi * turn / SIDES
    c, s = np.cos(angle), np.sin(angle)
    d = np.asarray(goal, float) - pivot
    return pivot + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
