"""Resolution ordering (the paper's §5.1, Algorithm 3) and the conflict sets.

A robot ranks itself against each robot its sensors detect using what that
robot announced (its layer and its neighbour count) and its id: lower layer
first, then more neighbours, then the lower id. Two robots agree on their
order only if they compare the same announcements: a robot ranks itself
against a neighbour's announcement of the same beacon number as its own
(``plans_before``), and a neighbour whose announcement of that number it
lacks counts as planning first. So two robots never both rank themselves
first, whatever was lost; at worst both wait, until the round's deadline.
"""

from __future__ import annotations

from dataclasses import dataclass

from .messages import RobotId


@dataclass(frozen=True, slots=True, order=True)
class Rank:
    """Sorts first for the robot that plans first."""

    layer: int
    minus_neighbours: int
    robot: RobotId

    @classmethod
    def of(cls, robot: RobotId, layer: int, neighbours: int) -> "Rank":
        return cls(layer, -neighbours, robot)


def collision_conflicts(me: Rank, others: dict) -> list:
    """C_n,col: the robots among ``others`` (robot -> Rank) that plan before
    ``me`` (Algorithm 3)."""
    return [robot for robot, rank in others.items() if rank < me]


def communication_conflicts(access: RobotId | None) -> list:
    """C_n,com: the access robot, if any (empty for the leader and for a
    disconnected robot)."""
    return [] if access is None else [access]


def plans_before(me: Rank, other: Rank | None) -> bool:
    """Does the other robot plan before ``me``? ``other`` is its announcement
    of the same beacon number as ``me``'s, or None when that one was not
    heard: then it does (see the module doc)."""
    return other is None or other < me
