"""The messages robots broadcast: typed, frozen values, dispatched by type.

Only what a real robot could put in a packet goes in here: no references to
another robot's state, no simulator objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

RobotId = Union[int, str]


@dataclass(frozen=True, slots=True)
class Beacon:
    """A robot's periodic hello: what Algorithm 3 needs to know of a neighbour
    (its layer and how many robots its sensors detect), and where it is.

    ``layer`` is None while the robot has no routing state.
    """

    KIND = "BEACON"
    robot: RobotId
    seq: int
    layer: int | None
    neighbours: int
    position: tuple[float, float] | None = None
    # `safe` only: the robots it heard from in the last beacon period (None: not said);
    # a robot missing from it answers with its newest plan
    heard: tuple | None = None




@dataclass(frozen=True, slots=True)
class Plan:
    """PLAN(robot, round, trajectory): a robot's predicted trajectory for a
    planning round (paper Algorithm 4). The trajectory is immutable by
    contract: nobody changes a Trajectory after creating it."""

    KIND = "PLAN"
    robot: RobotId
    round: int
    trajectory: object  # core.trajectory.Trajectory
    distress: bool = False  # no feasible plan this round: robots ranked before it keep clear
    near: RobotId | None = None  # the robot this plan stays in radio range of, if any
    # robots whose plan of the previous round the sender held when it decided this
    # one (None: not said); a robot missing from it re-sends its plan
    holds: tuple | None = None
    # the sender has come no nearer its goal for several rounds (`safe`): a
    # robot at its goal that stays near it may stay near another relay instead
    stalled: bool = False
    # sent on by a neighbour of ``robot`` that heard nothing from it for a round
    # although it should have (`safe`: it has crashed, docs/safety.md)
    relayed: bool = False
    # replaces the sender's earlier PLAN of the same round: a neighbour's plan
    # sent on to it after it decided changed the decision (`safe`, docs/safety.md)
    revised: bool = False
    # where the sender is going (`safe` with planner.lane: robots whose straight
    # runs would meet keep right, docs/safety.md); None: not said
    goal: tuple[float, float] | None = None
    # on its detour the sender finds robots at rest wall it in (`safe` with
    # planner.detour): the robots round it step back (docs/safety.md)
    walled: bool = False
