"""A robot in the world: its own clock, its radio handler, its neighbour table.

The robot does not own its position (the Kinematics does) or the medium (the
Radio does); it only decides what to send and what to make of what it hears.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import simpy

from ..core.messages import Beacon, RobotId
from ..scenario.model import Robot
from .kinematics import Kinematics
from .radio import Radio


class Clock:
    """A robot's local clock: local = t * (1 + drift) + offset, t the sim time."""

    def __init__(self, offset: float = 0.0, drift: float = 0.0):
        self.offset = offset
        self.rate = 1.0 + drift

    def local(self, t: float) -> float:
        return t * self.rate + self.offset

    def sim_time(self, local: float) -> float:
        return (local - self.offset) / self.rate


def periodic(env: simpy.Environment, clock: Clock, period: float, action: Callable[[int], None]):
    """Process: call ``action(k)`` at each local time k * period from now on."""
    k = math.ceil(clock.local(env.now) / period - 1e-9)
    while True:
        t_k = clock.sim_time(k * period)
        if t_k >= env.now:
            yield env.timeout(t_k - env.now)
            action(k)
        k += 1


@dataclass(frozen=True, slots=True)
class NeighbourInfo:
    """What a robot last heard from a neighbour, and when."""

    heard_at: float
    layer: int | None
    neighbours: int


class RobotAgent:
    def __init__(self, env: simpy.Environment, index: int, spec: Robot, radio: Radio,
                 kinematics: Kinematics, sensed: Callable[[int], int]):
        self.env = env
        self.index = index
        self.spec = spec
        self.id: RobotId = spec.id
        self.clock = Clock(spec.params.clock_offset, spec.params.clock_drift)
        self.radio = radio
        self.kinematics = kinematics
        self._sensed = sensed
        self.layer: int | None = None  # no routing state in this build
        self.neighbours: dict[RobotId, NeighbourInfo] = {}
        self._on = {Beacon: self._on_beacon}
        radio.attach(index, self.receive)

    def receive(self, message) -> None:
        self._on[type(message)](message)

    def _on_beacon(self, beacon: Beacon) -> None:
        self.neighbours[beacon.robot] = NeighbourInfo(self.env.now, beacon.layer,
                                                      beacon.neighbours)

    def send_beacon(self, k: int) -> None:
        self.radio.broadcast(self.index, Beacon(self.id, k, self.layer, self._sensed(self.index)))

    def run(self, trajectory, beacon_period: float):
        """The robot's process: set off along ``trajectory``, beacon periodically."""
        self.kinematics.follow(self.index, trajectory)
        yield from periodic(self.env, self.clock, beacon_period, self.send_beacon)
