"""The validated scenario: frozen dataclasses, one place for every key.

Each field's default and meaning live here and nowhere else. The loader
(``manet_sim.scenario.load``) turns a YAML document into these objects, and
docs/scenario.md is generated from them (docs/make_scenario_reference.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Union

from ..core.messages import RobotId

ALGORITHMS = ("direct", "collision-only", "fixed-topology", "adaptive")
"""Every algorithm name a scenario may ask for (SPEC §2)."""

MAX_ROBOTS = 10_000
"""The largest team a scenario may describe; larger requests are refused."""

Vec2 = tuple[float, float]


# --- value checks: each returns None when fine, else "expected ..." text ----

Check = Callable[[object], "str | None"]


def bounds(**schema) -> Callable[[Check], Check]:
    """Give a check the JSON-Schema keywords that hold when it passes, as
    its ``json_schema`` attribute (read by scenario.schema and .reference)."""
    def mark(check: Check) -> Check:
        check.json_schema = schema  # type: ignore[attr-defined]
        return check
    return mark


@bounds(exclusiveMinimum=0)
def positive(x: float) -> str | None:
    return None if x > 0 else "expected a positive number"


@bounds(minimum=0)
def non_negative(x: float) -> str | None:
    return None if x >= 0 else "expected a number >= 0"


@bounds(minimum=0, maximum=1)
def probability(x: float) -> str | None:
    return None if 0 <= x <= 1 else "expected a probability in [0, 1]"


def at_least(bound: float) -> Check:
    @bounds(minimum=bound)
    def check(x: float) -> str | None:
        return None if x >= bound else f"expected a number >= {bound:g}"
    return check


def in_range(low: float, high: float) -> Check:
    @bounds(exclusiveMinimum=low, maximum=high)
    def check(x: float) -> str | None:
        return None if low < x <= high else f"expected a number in ({low:g}, {high:g}]"
    return check


def at_least_below(low: float, high: float) -> Check:
    @bounds(minimum=low, exclusiveMaximum=high)
    def check(x: float) -> str | None:
        return None if low <= x < high else f"expected a number in [{low:g}, {high:g})"
    return check


def one_of(names: tuple[str, ...]) -> Check:
    @bounds(enum=list(names))
    def check(x: str) -> str | None:
        return None if x in names else f"expected one of {', '.join(names)}"
    return check


def key(doc: str, default=None, *, check: Check | None = None, required: bool = False):
    """A scenario key: its meaning (with unit), default and value check."""
    meta = {"doc": doc, "check": check, "required": required}
    if required:
        return field(metadata=meta)
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable default")
    return field(default=default, metadata=meta)


# --- the sections ---------------------------------------------------------


@dataclass(frozen=True)
class TimeConfig:
    t_max: float = key("s; the mission is cut off here", 60.0, check=positive)
    Ts: float = key("s; routing update period (leader's SYNC flood)", 0.5, check=positive)
    Tc: float = key("s; planning update period, must not exceed Tp", 0.5, check=positive)
    Tp: float = key("s; planning horizon", 2.0, check=positive)
    beacon_period: float = key(
        "s; period of each robot's neighbour beacon (layer and neighbour count)",
        0.5, check=positive)
    sample_step: float = key(
        "s; step of the trace samples in trajectories.csv and of every metric",
        0.05, check=in_range(0.0, 0.05))
    linger: float = key(
        "s; the run ends once every robot has been at its goal and stopped this long",
        1.0, check=non_negative)


@dataclass(frozen=True)
class RobotParams:
    """The per-robot physical parameters; `robot_defaults` and each robot entry."""

    radius: float = key("m; safety disc R_n", 0.15, check=positive)
    comm_range: float = key("m; radio range Rbar_n, must exceed every radius sum", 3.0,
                            check=positive)
    sensor_range: float = key("m; range of the on-board detection sensors", 1.5,
                              check=positive)
    max_speed: float = key("m/s; u_max", 1.0, check=positive)
    max_accel: float = key("m/s^2; a_max", 1.0, check=positive)
    clock_offset: float = key(
        "s; the robot's local clock reads sim time * (1 + clock_drift) + clock_offset; "
        "its periodic activities fire at local times", 0.0)
    clock_drift: float = key("dimensionless rate error of the robot's clock (1e-4 = 100 ppm)",
                             0.0, check=lambda x: None if abs(x) < 0.01
                             else "expected |drift| < 0.01")


@dataclass(frozen=True)
class Robot:
    id: RobotId = key("integer or string, unique; all ids of one type", required=True)
    start: Vec2 = key("m; [x, y] at t = 0 (at rest)", required=True)
    goal: Vec2 = key("m; [x, y] to reach", required=True)
    params: RobotParams = field(default_factory=RobotParams)


@dataclass(frozen=True)
class ConstantDelay:
    model = "constant"
    value: float = key("s; every delivery takes this long", 0.002, check=non_negative)


@dataclass(frozen=True)
class UniformDelay:
    model = "uniform"
    low: float = key("s; shortest delay", required=True, check=non_negative)
    high: float = key("s; longest delay, at least low", required=True, check=non_negative)


@dataclass(frozen=True)
class DistanceDelay:
    model = "distance"
    base: float = key("s; fixed part of the delay", 0.001, check=non_negative)
    per_meter: float = key("s/m; added per metre between sender and receiver", 0.0,
                           check=non_negative)


DELAY_MODELS = {cls.model: cls for cls in (ConstantDelay, UniformDelay, DistanceDelay)}
DelayModel = Union[ConstantDelay, UniformDelay, DistanceDelay]


@dataclass(frozen=True)
class NoJitter:
    model = "none"


@dataclass(frozen=True)
class UniformJitter:
    model = "uniform"
    max: float = key("s; each delivery is late by a uniform draw in [0, max]", required=True,
                     check=non_negative)


@dataclass(frozen=True)
class ExponentialJitter:
    model = "exponential"
    mean: float = key("s; each delivery is late by an exponential draw of this mean",
                      required=True, check=non_negative)


JITTER_MODELS = {cls.model: cls for cls in (NoJitter, UniformJitter, ExponentialJitter)}
JitterModel = Union[NoJitter, UniformJitter, ExponentialJitter]


@bounds(exclusiveMinimum=0, maximum=1)
def probability_above_zero(x: float) -> str | None:
    return None if 0 < x <= 1 else "expected a probability in (0, 1]"


@dataclass(frozen=True)
class BurstLoss:
    """Gilbert–Elliott loss: every directed link (sender, receiver) is good or
    bad, and steps its two-state Markov chain once per message sent on it."""

    p_bad: float = key("per message on a good link: probability that it turns bad "
                       "(0: no bursts)", 0.0, check=probability)
    p_good: float = key("per message on a bad link: probability that it turns good "
                        "(mean burst length 1 / p_good messages)", 0.25,
                        check=probability_above_zero)
    loss_bad: float = key("probability that a message on a bad link is lost", 1.0,
                          check=probability)
    loss_good: float = key("probability that a message on a good link is lost", 0.0,
                           check=probability)

    @property
    def mean_loss(self) -> float:
        """The long-run share of messages lost on one link."""
        bad = self.p_bad / (self.p_bad + self.p_good)
        return bad * self.loss_bad + (1 - bad) * self.loss_good


@dataclass(frozen=True)
class RadioConfig:
    delay: DelayModel = key(
        "delivery delay model: {model: constant, value} | {model: uniform, low, high} | "
        "{model: distance, base, per_meter}", ConstantDelay())
    loss: float = key("probability that one receiver misses one message (independent, "
                      "on top of any burst loss)", 0.0, check=probability)
    burst: BurstLoss = field(default_factory=BurstLoss)
    jitter: JitterModel = key(
        "extra delay on top of the delay model, per delivery: {model: none} | "
        "{model: uniform, max} | {model: exponential, mean}", NoJitter())


@dataclass(frozen=True)
class RoutingConfig:
    timeout: float = key(
        "rounds (x Ts) without a new update after which a robot counts itself "
        "disconnected (layer N, no access robot)", 1.5, check=positive)
    election: float = key(
        "rounds without a new update after which the next robot in the team's order "
        "takes over as leader (one more round per further robot); more than timeout",
        2.0, check=positive)
    hop_delay: float = key("s; processing time between adopting a SYNC and rebroadcasting it",
                           0.0, check=non_negative)


EVENT_ACTIONS = ("fail", "recover", "leader_change")


CRASH_MODES = ("coast", "brake")
PROFILES = ("safe", "paper", "tuned")


@dataclass(frozen=True)
class Event:
    """One scheduled change: ``{t: 5.0, fail: 3}``, ``{t: 9.0, recover: 3}``,
    ``{t: 4.0, leader_change: 2}``; a ``fail`` may add ``mode: coast | brake``
    (what the crashed robot's controller does: follow its committed
    trajectory to rest, the default, or stop at a_max from where it is)."""

    t: float
    action: str
    robot: RobotId
    mode: str = key("with `fail`: coast (follow the committed trajectory to rest) | brake "
                    "(stop at a_max from where it is)", "coast", check=one_of(CRASH_MODES))


# Defaults that depend on planner.profile: `paper` runs Algorithms 3-4 as the
# paper writes them, `safe` is the planner of docs/safety.md. A key left out of
# a scenario takes its profile's value (listed in each key's doc).
PROFILE_DEFAULTS = {
    "paper": {"knots": 4, "progress_weight": 0.0, "lookahead_weight": 0.0,
              "terminal_weight": 0.0, "handover": 0, "free_start": False, "sidestep": False,
              "relaxed": False, "distress": False, "last_access": False, "right_hand": 0.0,
              "keep_reach": False, "lane": 0.0, "follow_share": 0.0, "search": False,
              "detour": False, "relax_fade": 1.0, "last_access_unlinked": False},
    # the paper's planner with every addition of the earlier default on
    "tuned": {"knots": 4, "progress_weight": 0.5, "lookahead_weight": 100.0,
              "terminal_weight": 0.01, "handover": 2, "free_start": True, "sidestep": True,
              "relaxed": True, "distress": True, "last_access": True, "right_hand": 0.0,
              "keep_reach": False, "lane": 0.0, "follow_share": 0.0, "search": False,
              "detour": False, "relax_fade": 1.0, "last_access_unlinked": False},
    "safe": {"knots": 8, "progress_weight": 0.5, "lookahead_weight": 0.0,
             "terminal_weight": 0.0, "handover": 2, "free_start": False, "sidestep": False,
             "relaxed": True, "distress": False, "last_access": True, "right_hand": 0.3,
             "keep_reach": True, "lane": 1.6, "follow_share": 0.4, "search": True,
             "detour": True, "relax_fade": 0.25, "last_access_unlinked": True},
}


def _profiled(doc: str, check: Check | None = None):
    values = ", ".join(f"{name}: {d[doc.split(':')[0]]!r}" for name, d in PROFILE_DEFAULTS.items())
    key_name, text = doc.split(":", 1)
    return key(f"{text.strip()} (default by planner.profile; {values})".replace("True", "true")
               .replace("False", "false"), None, check=check)


@dataclass(frozen=True)
class PlannerConfig:
    profile: str = key("safe | paper | tuned: the safe planner of docs/safety.md; "
                       "Algorithms 3-4 as the paper writes them (SLSQP, the paper's cost, "
                       "nothing added); or the paper's with every addition of the earlier "
                       "default on (docs/additions.md). Sets the defaults of the keys below "
                       "that say so", "safe", check=one_of(PROFILES))
    knots: int = _profiled("knots: number of equal B-spline segments over Tp", at_least(1))
    compute_time: float = key("s; modelled time one solve takes; less than Tc", 0.0,
                              check=non_negative)
    wait_fraction: float = key(
        "share of Tc a robot waits for its predecessors' plans before planning against "
        "the latest predictions it has; under `safe` the plan takes effect at this point "
        "of the round, for every robot", 0.5, check=in_range(0.0, 1.0))
    plan_copies: int = key(
        "times each PLAN is broadcast (1: once, as in the paper; more: repeated "
        "copy_gap apart, so that one loss does not make a stale round)", 1,
        check=at_least(1))
    copy_gap: float = key("s; time between the copies of a PLAN", 0.01, check=positive)
    progress_weight: float = _profiled(
        "progress_weight: weight of the mean squared distance to the goal over the horizon, "
        "added to the paper's terminal cost so that moving now beats moving later",
        non_negative)
    lookahead_weight: float = _profiled(
        "lookahead_weight: `paper` only: penalty on a straight run from the plan's end to the "
        "goal passing close to an avoided neighbour (the tuned planner used 100)", non_negative)
    terminal_weight: float = _profiled(
        "terminal_weight: `paper` only: weight on |v(T)|^2 (and a tenth of it on |a(T)|^2), so "
        "that a robot comes to rest on its goal (the tuned planner used 0.01)", non_negative)
    handover: int = _profiled(
        "handover: relays besides the access robot a robot may plan to stay in range of, so "
        "that routing can move it to another relay (`adaptive`)", at_least(0))
    free_start: bool = _profiled(
        "free_start: `paper` only: a robot setting off from rest picks its first acceleration "
        "freely")
    sidestep: bool = _profiled(
        "sidestep: `paper` only: extra SLSQP starts stepping aside of a head-on neighbour")
    relaxed: bool = _profiled(
        "relaxed: when no plan keeps the robot in range, follow the one that strays least "
        "(a relaxed round) instead of failing")
    relax_fade: float = _profiled(
        "relax_fade: `safe` only: in a relaxed round, the share of the straying its plan starts "
        "with that the plan's end may still have, less in step along the horizon, so that a "
        "robot out of reach plans its way back; not for a robot at its goal (1: the same all "
        "along; docs/safety.md)",
        in_range(0.0, 1.0))
    distress: bool = _profiled(
        "distress: `paper` only: a robot with no feasible plan says so, and robots ranked "
        "before it keep clear of it")
    last_access: bool = _profiled(
        "last_access: after missed updates, keep staying near the last access robot while it "
        "still beacons from a layer (`safe`: or its PLANs still come)")
    last_access_unlinked: bool = _profiled(
        "last_access_unlinked: with last_access, also while the last access robot has lost "
        "its own link (it beacons from no layer), as one lost SYNC cuts off the whole subtree "
        "below it at once, which then keeps together until the next update instead of "
        "drifting apart; under `safe`, near the relay the robot last handed over to instead, "
        "if that is whom its committed plan stays near (docs/safety.md)")
    right_hand: float = _profiled(
        "right_hand: `safe` only: pull to the right, at this weight, when a neighbour blocks "
        "the way (the tie-breaking rule of docs/safety.md)", non_negative)
    keep_reach: bool = _profiled(
        "keep_reach: `safe` only: a robot within goal_tolerance of its goal may stay where "
        "it is in radio reach of a resting robot it stays near, though closer to the edge "
        "than the 2 cm a plan keeps (never closer than 1 mm), so that it stays a relay "
        "others can use (docs/model.md)")
    search: bool = _profiled(
        "search: `safe` only: a robot that has come no nearer its goal for 12 rounds, held "
        "at the edge of a resting access robot's reach with its goal beyond it and no relay "
        "in range that reaches the goal, sweeps along that edge, further each time, until "
        "one comes in range (`adaptive`; docs/safety.md)")
    detour: bool = _profiled(
        "detour: `safe` only: a robot that has come no nearer its goal for 4 rounds, while "
        "the robot it stays near reaches that goal, aims along the shortest way to it round "
        "the robots at rest near it, instead of straight at it, until it arrives; where "
        "they leave it no way, it says so, and the robots near it step back (docs/safety.md)")
    lane: float = _profiled(
        "lane: m; `safe` only: a robot whose straight run to its goal meets those of three "
        "or more neighbours aims along a lane, its start-to-goal line moved up to this far "
        "to its right, so that crowds making for one place pass on the right (0: off; "
        "docs/safety.md). Its PLANs then carry its goal", non_negative)
    follow_share: float = _profiled(
        "follow_share: `safe` only: of two robots whose committed plans move the same way "
        "along their separating line's normal, the one behind gets up to this much more "
        "than half of the line's slack (a quarter metre of motion gives all of it), so that "
        "a robot following another keeps its speed (0: the line halves the slack; below "
        "0.5, so that the robot ahead keeps room to replan; docs/safety.md)",
        at_least_below(0.0, 0.5))
    leash: float = key(
        "m; `safe` only: how far a plan may take a robot from where it starts; 0: the largest "
        "value for which docs/safety.md's guarantee holds for this team", 0.0,
        check=non_negative)
    frozen_after: int = key(
        "`safe` only: rounds a robot that should be heard may stay silent before the others "
        "take it for crashed and plan around its last trajectory", 4, check=at_least(1))
    courtesy_weight: float = key(
        "`paper` only: weight of the soft clearance a robot keeps from sensed robots ranked "
        "after it (0: none, the paper's Algorithm 3)", 0.0, check=non_negative)
    courtesy_zone: float = key("m beyond R_i + R_j over which that clearance is kept", 0.3,
                               check=positive)

    def __post_init__(self):
        defaults = PROFILE_DEFAULTS.get(self.profile, PROFILE_DEFAULTS["safe"])
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Scenario:
    name: str = key("short name used in output folders", required=True)
    robots: tuple[Robot, ...] = key(f"list of 1 to {MAX_ROBOTS} robot entries", required=True)
    leader: RobotId = key("id of the leader robot (layer 0, network gateway)", required=True)
    description: str = key("free text", "")
    seed: int = key("master seed; every random stream is derived from it", 0,
                    check=non_negative)
    algorithm: str = key(" | ".join(ALGORITHMS), "adaptive", check=one_of(ALGORITHMS))
    time: TimeConfig = field(default_factory=TimeConfig)
    robot_defaults: RobotParams = field(default_factory=RobotParams)
    radio: RadioConfig = field(default_factory=RadioConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    routing: RoutingConfig = field(default_factory=RoutingConfig)
    events: tuple[Event, ...] = key(
        "list of {t, fail | recover | leader_change: robot id}, in any order", ())
    goal_tolerance: float = key("m; a robot has arrived within this distance of its goal",
                                0.05, check=positive)
    source: str = field(default="<dict>", compare=False,
                        metadata={"doc": None, "internal": True})

    @property
    def ids(self) -> tuple[RobotId, ...]:
        return tuple(r.id for r in self.robots)

    @property
    def leader_index(self) -> int:
        return self.ids.index(self.leader)

