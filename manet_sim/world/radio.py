"""The radio medium: range-gated broadcast with delay and loss (SPEC §2).

A broadcast by robot s at time t reaches every other robot j with
|p_s(t) - p_j(t)| <= min(Rbar_s, Rbar_j), the range being checked once, at
send time. Each receiver independently loses the message with probability
``loss``; the others get it after a delay drawn from the delay model. Delay
and loss draw from their own seeded streams.

Every delivery is one SimPy timeout with one callback (no process per
message). The in-range set of a sender is computed by one vectorised
distance computation and reused only while the kinematics' epoch is
unchanged (provably no robot has moved) and no radio was switched on or off.
A radio that is off (a failed robot) is not among the receivers; a message
already in flight to a robot that fails is dropped on arrival. SimPy orders equal-time events by creation, so two messages with
equal delay on one link arrive in the order they were sent.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import simpy

from ..core.geometry import in_range, squared_distances
from ..core.streams import stream
from ..scenario.model import ConstantDelay, DelayModel, DistanceDelay, UniformDelay
from ..trace import MessageLog
from .kinematics import Kinematics

Handler = Callable[[object], None]


def delay_sampler(model: DelayModel, rng: np.random.Generator) -> Callable[[np.ndarray], np.ndarray | float]:
    """A function from squared link lengths to delivery delays."""
    if isinstance(model, ConstantDelay):
        value = float(model.value)
        return lambda d2: value
    if isinstance(model, UniformDelay):
        low, high = float(model.low), float(model.high)
        if low == high:
            return lambda d2: low
        return lambda d2: rng.uniform(low, high, len(d2))
    if isinstance(model, DistanceDelay):
        base, per_m = float(model.base), float(model.per_meter)
        return lambda d2: base + per_m * np.sqrt(d2)
    raise TypeError(f"unknown delay model {model!r}")


class Radio:
    def __init__(self, env: simpy.Environment, kinematics: Kinematics, comm_range: np.ndarray,
                 delay: DelayModel, loss: float, seed: int, log: MessageLog):
        self.env = env
        self.kinematics = kinematics
        self.comm_range = np.asarray(comm_range, dtype=float)
        n = len(self.comm_range)
        self._uniform_range = bool(np.all(self.comm_range == self.comm_range[0]))
        self._delay = delay_sampler(delay, stream(seed, "radio.delay"))
        self._loss = float(loss)
        self._loss_rng = stream(seed, "radio.loss")
        self._handlers: list[Handler | None] = [None] * n
        self._in_range: list[tuple | None] = [None] * n  # per sender: (epoch, idx, list, d2)
        self._up = np.ones(n, dtype=bool)
        self._up_version = 0
        self.log = log

    def attach(self, i: int, handler: Handler) -> None:
        """``handler(message)`` is called at every delivery to robot i."""
        self._handlers[i] = handler

    def set_up(self, i: int, up: bool) -> None:
        """Switch robot i's radio on or off; a radio that is off hears nothing."""
        if self._up[i] != up:
            self._up[i] = up
            self._up_version += 1

    def receivers(self, sender: int) -> tuple[np.ndarray, list[int], np.ndarray]:
        """Robots in range of ``sender`` now (as an array and a list) and their
        squared distances."""
        epoch = (self.kinematics.epoch(), self._up_version)
        cached = self._in_range[sender]
        if cached is not None and cached[0] == epoch:
            return cached[1], cached[2], cached[3]
        d2 = squared_distances(self.kinematics.positions(), sender)
        if self._uniform_range:
            mask = in_range(d2, self.comm_range[0], self.comm_range[0])
        else:
            mask = in_range(d2, self.comm_range, self.comm_range[sender])
        mask[sender] = False
        mask &= self._up
        idx = np.flatnonzero(mask)
        idx.setflags(write=False)  # shared by the log records
        result = (idx, idx.tolist(), d2[idx])
        self._in_range[sender] = (epoch, *result)
        return result

    def broadcast(self, sender: int, message) -> None:
        receivers, targets, d2 = self.receivers(sender)
        delays = self._delay(d2)
        lost = None
        if self._loss > 0 and targets:
            lost = self._loss_rng.random(len(targets)) < self._loss
        self.log.record(self.env.now, sender, message, receivers, delays, lost)
        if not targets:
            return
        timeout, deliver = self.env.timeout, self._deliver
        if lost is not None:
            keep = ~lost
            targets = receivers[keep].tolist()
            if np.ndim(delays):
                delays = delays[keep]
        if np.ndim(delays) == 0:
            for j in targets:
                timeout(delays, (j, message)).callbacks.append(deliver)
        else:
            for j, d in zip(targets, delays.tolist()):
                timeout(d, (j, message)).callbacks.append(deliver)

    def _deliver(self, event) -> None:
        j, message = event._value
        handler = self._handlers[j]
        if handler is not None:
            handler(message)
