"""Scaled wall-clock time on an asyncio loop, behind the part of SimPy's
Environment the world uses: ``now``, ``timeout``, ``event``, ``any_of`` and
``process``. The world's robots, radio and planners run on it unchanged.

``now`` is read from the loop's monotonic clock each time it is asked:
simulated seconds since the start times ``speed``, so work done between two
events (a solve) takes time, as it does on a robot. Callbacks run from the
loop, in the order their times come; an exception in one stops the run and
is raised from ``until``.
"""

from __future__ import annotations

import asyncio
from typing import Any, Callable, Generator


class LiveEvent:
    """An event: ``callbacks`` run once when it fires; ``value`` then holds
    what it fired with."""

    def __init__(self, env: "LiveEnv"):
        self.env = env
        self.callbacks: list[Callable[["LiveEvent"], None]] | None = []
        self.triggered = False
        self.value: Any = None

    def succeed(self, value: Any = None) -> "LiveEvent":
        if self.triggered:
            raise RuntimeError("the event has already fired")
        self.triggered = True
        self.value = value
        self.env._soon(self._fire)
        return self

    def _fire(self) -> None:
        callbacks, self.callbacks = self.callbacks, None
        for fn in callbacks:
            fn(self)


class LiveEnv:
    def __init__(self, loop: asyncio.AbstractEventLoop, speed: float = 1.0,
                 initial_time: float = 0.0):
        if not speed > 0:
            raise ValueError("speed must be positive")
        self.loop = loop
        self.speed = float(speed)
        self.initial_time = float(initial_time)
        self._origin = loop.time()
        self._handles: set[asyncio.Handle] = set()
        self._failure: asyncio.Future = loop.create_future()
        self.closed = False

    @property
    def now(self) -> float:
        return self.initial_time + (self.loop.time() - self._origin) * self.speed

    def wall(self, t: float) -> float:
        """The loop time at which simulated time t comes."""
        return self._origin + (t - self.initial_time) / self.speed

    def _guard(self, fn: Callable, *args) -> None:
        if self.closed:
            return
        try:
            fn(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to whoever awaits the run
            if not self._failure.done():
                self._failure.set_exception(exc)

    def _soon(self, fn: Callable, *args) -> None:
        if not self.closed:
            self.loop.call_soon(self._guard, fn, *args)

    def call_at(self, t: float, fn: Callable, *args) -> None:
        """Call ``fn(*args)`` at simulated time t (at once if t has passed)."""
        if self.closed:
            return
        handle: asyncio.TimerHandle | None = None

        def run() -> None:
            self._handles.discard(handle)
            self._guard(fn, *args)

        handle = self.loop.call_at(self.wall(t), run)
        self._handles.add(handle)

    def timeout(self, delay: float, value: Any = None) -> LiveEvent:
        """An event ``delay`` from now. A negative delay means the moment has
        passed while the caller worked it out (time runs on here): at once."""
        ev = LiveEvent(self)
        self.call_at(self.now + max(delay, 0.0), ev.succeed, value)
        return ev

    def event(self) -> LiveEvent:
        return LiveEvent(self)

    def any_of(self, events: list[LiveEvent]) -> LiveEvent:
        """Fires when the first of ``events`` does."""
        out = LiveEvent(self)

        def first(_ev: LiveEvent) -> None:
            if not out.triggered:
                out.succeed()

        for ev in events:
            if ev.triggered:
                first(ev)
            else:
                ev.callbacks.append(first)
        return out

    def process(self, generator: Generator) -> LiveEvent:
        """Run a SimPy-style process: each event it yields resumes it with
        that event's value; the returned event fires when it returns."""
        done = LiveEvent(self)

        def step(value: Any = None) -> None:
            try:
                target = generator.send(value)
            except StopIteration as stop:
                done.succeed(stop.value)
                return
            if target.callbacks is None:  # already fired
                self._soon(step, target.value)
            else:
                target.callbacks.append(lambda ev: step(ev.value))

        self._soon(step)
        return done

    async def until(self, event: LiveEvent) -> None:
        """Wait until ``event`` fires; an exception in any callback is raised here."""
        finished = self.loop.create_future()
        event.callbacks.append(lambda _ev: finished.done() or finished.set_result(None))
        await asyncio.wait([finished, self._failure], return_when=asyncio.FIRST_COMPLETED)
        if self._failure.done():
            self._failure.result()

    def close(self) -> None:
        """Cancel every pending timer; nothing runs after this."""
        self.closed = True
        for handle in self._handles:
            handle.cancel()
        self._handles.clear()
        if not self._failure.done():
            self._failure.cancel()
