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

from ..core.geometry import in_range, squared_distances_xy
from ..core.streams import stream
from ..scenario.model import ConstantDelay, DelayModel, DistanceDelay, UniformDelay
from ..trace import MessageLog
from .kinematics import Kinematics

Handlers = dict  # message class -> callable(message), one table per robot


def delay_sampler(model: DelayModel, rng: np.random.Generator
                  ) -> Callable[[np.ndarray, np.ndarray], np.ndarray | float]:
    """A function (squared distances to everyone, receivers) -> the
    receivers' delivery delays (one number when they are all equal)."""
    if isinstance(model, ConstantDelay):
        value = float(model.value)
        return lambda d2, idx: value
    if isinstance(model, UniformDelay):
        low, high = float(model.low), float(model.high)
        if low == high:
            return lambda d2, idx: low
        return lambda d2, idx: rng.uniform(low, high, len(idx))
    if isinstance(model, DistanceDelay):
        base, per_m = float(model.base), float(model.per_meter)
        return lambda d2, idx: base + per_m * np.sqrt(d2[idx])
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
        self._n = n
        self._handlers: dict[type, list] = {}  # message class -> callable per robot (or None)
        self._in_range: list[tuple | None] = [None] * n  # per sender: (epoch, idx, list, d2)
        self._up = np.ones(n, dtype=bool)
        self._up_version = 0
        self._some_down = False
        self.log = log

    def attach(self, i: int, handlers: Handlers) -> None:
        """At every delivery to robot i, ``handlers[type(message)](message)``
        is called; a message of a type robot i has no handler for is dropped."""
        for kind, fn in handlers.items():
            self._handlers.setdefault(kind, [None] * self._n)[i] = fn

    def set_up(self, i: int, up: bool) -> None:
        """Switch robot i's radio on or off; a radio that is off hears nothing."""
        if self._up[i] != up:
            self._up[i] = up
            self._up_version += 1
            self._some_down = not self._up.all()

    def receivers(self, sender: int) -> tuple[np.ndarray, list[int], np.ndarray]:
        """Robots in range of ``sender`` now (as an array and a list) and their
        squared distances."""
        epoch = (self.kinematics.epoch(), self._up_version)
        cached = self._in_range[sender]
        if cached is not None and cached[0] == epoch:
            return cached[1], cached[2], cached[3]
        x, y = self.kinematics.xy()
        d2 = squared_distances_xy(x, y, sender)
        if self._uniform_range:
            mask = in_range(d2, self.comm_range[0], self.comm_range[0])
        else:
            mask = in_range(d2, self.comm_range, self.comm_range[sender])
        mask[sender] = False
        if self._some_down:
            mask &= self._up
        idx = np.flatnonzero(mask)
        idx.setflags(write=False)  # shared by the log records
        result = (idx, idx.tolist(), d2)
        self._in_range[sender] = (epoch, *result)
        return result

    def broadcast(self, sender: int, message) -> None:
        receivers, targets, d2 = self.receivers(sender)
        delays = self._delay(d2, receivers)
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
            if not isinstance(delays, float):
                delays = delays[keep]
        if isinstance(delays, float):
            timeout(delays, (targets, message)).callbacks.append(self._deliver_all)
        else:
            for j, d in zip(targets, delays.tolist()):
                timeout(d, (j, message)).callbacks.append(deliver)

    def _deliver_all(self, event) -> None:
        targets, message = event._value
        handlers = self._handlers.get(type(message))
        if handlers is None:
            return
        for j in targets:
            fn = handlers[j]
            if fn is not None:
                fn(message)

    def _deliver(self, event) -> None:
        j, message = event._value
        handlers = self._handlers.get(type(message))
        if handlers is not None and handlers[j] is not None:
            handlers[j](message)
