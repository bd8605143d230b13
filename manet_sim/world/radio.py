"""The radio medium: range-gated broadcast with delay and loss (SPEC §2).

A broadcast by robot s at time t reaches every other robot j with
|p_s(t) - p_j(t)| <= min(Rbar_s, Rbar_j), the range being checked once, at
send time. Each receiver independently loses the message with probability
``loss`` (Bernoulli), and on top of that by Gilbert–Elliott burst loss: each
directed link (sender, receiver) is good or bad and steps its Markov chain
once per message sent on it, losing the message with ``loss_good`` or
``loss_bad``. The others get it after a delay drawn from the delay model plus
a jitter draw. Delay, jitter, Bernoulli loss and burst loss each draw from
their own seeded stream. Jitter makes delays differ per receiver and may
reorder two messages on one link (the routing's stamps are built for that).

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
from ..scenario.model import (
    BurstLoss,
    ConstantDelay,
    DelayModel,
    DistanceDelay,
    ExponentialJitter,
    JitterModel,
    NoJitter,
    UniformDelay,
    UniformJitter,
)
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


def jitter_sampler(model: JitterModel, rng: np.random.Generator
                   ) -> Callable[[int], np.ndarray] | None:
    """A function (number of receivers) -> their extra delays; None for none."""
    if isinstance(model, NoJitter):
        return None
    if isinstance(model, UniformJitter):
        high = float(model.max)
        return (lambda n: rng.uniform(0.0, high, n)) if high > 0 else None
    if isinstance(model, ExponentialJitter):
        mean = float(model.mean)
        return (lambda n: rng.exponential(mean, n)) if mean > 0 else None
    raise TypeError(f"unknown jitter model {model!r}")


class GilbertElliott:
    """Burst loss: the state of every directed link, stepped per message."""

    def __init__(self, model: BurstLoss, n: int, rng: np.random.Generator):
        self.p_bad, self.p_good = float(model.p_bad), float(model.p_good)
        self.loss = np.array([model.loss_good, model.loss_bad], dtype=float)
        self.n = n
        self.rng = rng
        self._bad: dict[int, np.ndarray] = {}  # sender -> bad flag per receiver

    def lost(self, sender: int, receivers: np.ndarray) -> np.ndarray:
        bad = self._bad.get(sender)
        if bad is None:
            bad = self._bad[sender] = np.zeros(self.n, dtype=bool)
        now = bad[receivers]
        u = self.rng.random((2, len(receivers)))
        now = np.where(now, u[0] >= self.p_good, u[0] < self.p_bad)
        bad[receivers] = now
        return u[1] < self.loss[now.astype(np.intp)]


class Radio:
    def __init__(self, env: simpy.Environment, kinematics: Kinematics, comm_range: np.ndarray,
                 delay: DelayModel, loss: float, seed: int, log: MessageLog,
                 burst: BurstLoss | None = None, jitter: JitterModel | None = None):
        self.env = env
        self.kinematics = kinematics
        self.comm_range = np.asarray(comm_range, dtype=float)
        n = len(self.comm_range)
        self._uniform_range = bool(np.all(self.comm_range == self.comm_range[0]))
        self._delay = delay_sampler(delay, stream(seed, "radio.delay"))
        self._loss = float(loss)
        self._loss_rng = stream(seed, "radio.loss")
        self._burst = (GilbertElliott(burst, n, stream(seed, "radio.burst"))
                       if burst is not None and burst.p_bad > 0 else None)
        self._jitter = jitter_sampler(jitter or NoJitter(), stream(seed, "radio.jitter"))
        self._n = n
        self._handlers: dict[type, list] = {}  # message class -> callable per robot (or None)
        self._in_range: list[tuple | None] = [None] * n  # per sender: (epoch, idx, list, d2)
        self._up = np.ones(n, dtype=bool)
        self._up_version = 0
        self._some_down = False
        self.log = log

    def attach(self, i: int, handlers: Handlers) -> None:
        """At every delivery to robot i, ``handlers[type(message)](message)``
        is called; a message of a type robot i has no handler for is dropped.
        Attach before the run: a message in flight keeps the handler it was
        sent to."""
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
        sent = self.transmit(sender, message)
        if sent is None:
            return
        targets, delays = sent
        timeout = self.env.timeout
        if isinstance(delays, float):
            timeout(delays, (targets, message)).callbacks.append(self._deliver_all)
            return
        # a delay per receiver: an event each, carrying the receiver's handler
        # (handlers are attached before the run and never change)
        handlers = self._handlers.get(type(message)) or [None] * self._n
        deliver = self._deliver_one
        for j, d in zip(targets, delays.tolist()):
            timeout(d, (handlers[j], message)).callbacks.append(deliver)

    def transmit(self, sender: int, message) -> tuple[list[int], float | np.ndarray] | None:
        """The air's part of a broadcast: who is in range now, who loses it,
        after what delay the others get it; logged. Returns (receivers,
        delays: one number or one per receiver), or None if nobody gets it."""
        receivers, targets, d2 = self.receivers(sender)
        delays = self._delay(d2, receivers)
        lost = None
        if targets:
            if self._jitter is not None:
                delays = delays + self._jitter(len(targets))
            if self._loss > 0:
                lost = self._loss_rng.random(len(targets)) < self._loss
            if self._burst is not None:
                bursts = self._burst.lost(sender, receivers)
                lost = bursts if lost is None else lost | bursts
        self.log.record(self.env.now, sender, message, receivers, delays, lost)
        if not targets:
            return None
        if lost is not None:
            keep = ~lost
            targets = receivers[keep].tolist()
            if not isinstance(delays, float):
                delays = delays[keep]
            if not targets:
                return None
        return targets, delays

    def deliver(self, j: int, message) -> None:
        """Hand ``message`` to robot j's handler for its type, if it has one."""
        handlers = self._handlers.get(type(message))
        if handlers is not None and handlers[j] is not None:
            handlers[j](message)

    def _deliver_all(self, event) -> None:
        targets, message = event.value
        handlers = self._handlers.get(type(message))
        if handlers is None:
            return
        for j in targets:
            fn = handlers[j]
            if fn is not None:
                fn(message)

    @staticmethod
    def _deliver_one(event) -> None:
        handler, message = event.value
        if handler is not None:
            handler(message)
