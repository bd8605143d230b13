"""Resolution ordering (the paper's §5.1, Algorithm 3) and the conflict sets.

A robot ranks itself against each robot its sensors detect using what that
robot announced (its layer and its neighbour count) and its id: lower layer
first, then more neighbours, then the lower id. Every robot compares the same
announced values, so all robots agree on the order of any pair and the
"waits for" graph of a round has no cycle.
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
