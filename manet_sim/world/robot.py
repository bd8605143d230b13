"""A robot in the world: its own clock, its radio handler, its routing
database and neighbour table, and whether it is up.

The robot does not own its position (the Kinematics does) or the medium (the
Radio does); the routing rules live in the pure ``core.routing.Router``. The
robot only turns events (ticks, deliveries, timers) into calls on the core
and sends what the core returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import simpy

from ..core.messages import Beacon, Plan, RobotId
from ..core.motion import braking_trajectory, direct_trajectory
from ..core.routing import Router, Sync
from ..core.trajectory import Trajectory, then
from ..scenario.model import Robot
from ..trace import NO_ACCESS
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


def periodic(env: simpy.Environment, clock: Clock, period: float, action: Callable[[int], None],
             phase: float = 0.0, late: float = 0.0):
    """Process: call ``action(k)`` at each local time (k + phase) * period from now on.
    A tick found up to ``late`` seconds overdue still runs, at once (live
    mode, where the loop can be late; in simulation ``late`` is 0)."""
    k = math.ceil((clock.local(env.now) - late) / period - phase - 1e-9)
    while True:
        t_k = clock.sim_time((k + phase) * period)
        if t_k >= env.now - late:
            yield env.timeout(max(t_k - env.now, 0.0))
            action(k)
        k += 1


@dataclass(frozen=True, slots=True)
class NeighbourInfo:
    """What a robot last heard from a neighbour, and when."""

    heard_at: float
    layer: int | None
    neighbours: int
    position: tuple[float, float] | None
    seq: int = -1  # the beacon's number


class RoutingTable:
    """Every robot's published routing state as arrays, for the sampler.

    Robots write their own row after each routing event; nothing reads
    another robot's row to make a decision.
    """

    def __init__(self, n: int, probe: Callable[[], None] | None = None):
        self.probe = probe
        self.layer = np.full(n, n, dtype=np.int64)
        self.access = np.full(n, NO_ACCESS, dtype=np.int64)
        self.stamp = np.full((n, 3), -1, dtype=np.int64)  # (term, update, precedence)
        self.alive = np.ones(n, dtype=bool)
        self.claims: dict[int, tuple] = {}  # robots that act as leader -> their stamp
        self._last_leader = 0

    def acting_leader(self) -> int:
        """The live robot with the newest stamp among those acting as leader;
        the last such robot if none is up."""
        live = [(stamp, i) for i, stamp in self.claims.items() if self.alive[i]]
        if live:
            self._last_leader = max(live)[1]
        return self._last_leader


class RobotAgent:
    def __init__(self, env: simpy.Environment, index: int, spec: Robot, radio: Radio,
                 kinematics: Kinematics, router: Router, table: RoutingTable,
                 index_of: dict, sensed: Callable[[int], int], hop_delay: float = 0.0):
        self.env = env
        self.index = index
        self.spec = spec
        self.id: RobotId = spec.id
        self.clock = Clock(spec.params.clock_offset, spec.params.clock_drift)
        self.radio = radio
        self.kinematics = kinematics
        self.router = router
        self.table = table
        self._index_of = index_of
        self._sensed = sensed
        self._hop_delay = hop_delay
        self.alive = True
        self.crash_mode: str | None = None  # how the controller carries on after a crash
        self.neighbours: dict[RobotId, NeighbourInfo] = {}
        self.planner = None  # a world.planning.RoundPlanner for the planning algorithms
        self.announced: tuple[int, int] = (router.layer, 0)  # (layer, neighbours) last beaconed
        self.announced_at: dict[int, tuple[int, int]] = {}  # beacon number -> what it said
        self.beacons: dict[RobotId, dict[int, NeighbourInfo]] = {}  # the last few, by number
        self._armed: float | None = None  # when the pending timer fires
        self._published: tuple | None = None  # the row last written to the table
        self._beacon_period = np.inf  # set by run()
        radio.attach(index, {Beacon: self._on_beacon, Sync: self._on_sync, Plan: self._on_plan})

    # --- radio ----------------------------------------------------------------

    def send(self, message) -> None:
        if self.alive:
            self.radio.broadcast(self.index, message)

    def _on_beacon(self, beacon: Beacon) -> None:
        if not self.alive:
            return
        info = NeighbourInfo(self.env.now, beacon.layer, beacon.neighbours, beacon.position,
                             beacon.seq)
        self.neighbours[beacon.robot] = info
        by_seq = self.beacons.setdefault(beacon.robot, {})
        by_seq[beacon.seq] = info
        by_seq.pop(beacon.seq - 3, None)
        if self.planner is not None and hasattr(self.planner, "on_beacon"):
            self.planner.on_beacon(beacon)

    def _on_plan(self, plan: Plan) -> None:
        if self.alive and self.planner is not None:
            self.planner.on_plan(plan)

    def send_beacon(self, k: int) -> None:
        if not self.alive:
            return
        layer = self.planner.announced_layer() if self.planner else self.router.layer
        self.announced = (layer, len(self._sensed(self.index)))
        self.announced_at[k] = self.announced
        self.announced_at.pop(k - 3, None)
        p = self.kinematics.positions()[self.index]
        heard = self.planner.heard() if self.planner is not None and hasattr(
            self.planner, "heard") else None
        self.send(Beacon(self.id, k, layer, self.announced[1], (float(p[0]), float(p[1])),
                         heard))

    # --- routing ----------------------------------------------------------------

    def _on_sync(self, msg: Sync) -> None:
        if not self.alive:
            return
        if self.planner is not None and hasattr(self.planner, "on_sync"):
            self.planner.on_sync(msg)
        out = self.router.on_sync(msg, self.env.now)
        if out:  # an ignored copy changes nothing
            self._routed(out)

    def routing_tick(self, k: int) -> None:
        if self.alive and self.router.is_leader:
            self._routed(self.router.leader_tick(k, self.env.now))

    def become_leader(self) -> None:
        self._routed(self.router.become_leader(self.env.now))

    def _routed(self, out: list) -> None:
        """Publish the new routing state, re-arm the timer, send what is due."""
        r, t, i = self.router, self.table, self.index
        access = NO_ACCESS if r.access is None else self._index_of[r.access]
        stamp = (-1, -1, -1) if r.term is None else (r.term, r.update, r.precedence)
        row = (r.layer, access, stamp)
        if row != self._published:
            self._published = row
            t.layer[i], t.access[i], t.stamp[i] = row
            if t.probe is not None:
                t.probe()
        if r.is_leader:
            t.claims[i] = r.stamp()
        elif t.claims:
            t.claims.pop(i, None)
        self._arm()
        for msg in out:
            if self._hop_delay > 0:
                self.env.timeout(self._hop_delay, msg).callbacks.append(
                    lambda ev: self.send(ev.value))
            else:
                self.send(msg)

    def _arm(self) -> None:
        """Make sure a timer fires no later than the router's deadline.

        Deadlines mostly move later (each adoption pushes them a round on), so
        a pending timer is kept and, when it fires early, re-armed: about one
        timer per robot per round instead of one per adoption.
        """
        d = self.router.deadline
        if d is None or (self._armed is not None and self._armed <= d):
            return
        self._armed = d
        ev = self.env.timeout(max(d - self.env.now, 0.0))
        ev.callbacks.append(lambda _ev: self._deadline(d))

    def _deadline(self, armed: float) -> None:
        if self._armed != armed:
            return  # superseded by an earlier timer
        self._armed = None
        d = self.router.deadline
        if d is None or not self.alive:
            return
        if self.env.now < d - 1e-9:
            self._arm()  # the deadline moved on since this timer was set
            return
        # peers still around: heard since the last update and within two beacon periods
        since = max(self.router.heard_at if self.router.heard_at is not None else -np.inf,
                    self.env.now - 2 * self._beacon_period)
        peers = sum(1 for info in self.neighbours.values() if info.heard_at >= since)
        self._routed(self.router.on_deadline(max(self.env.now, d), peers))

    # --- motion and faults ------------------------------------------------------

    def _drive_home(self, t0: float, after: Trajectory | None = None) -> None:
        """`direct`: the time-optimal straight line from where the robot comes
        to rest to its goal, starting at t0 or when it has stopped."""
        p = self.spec.params
        if after is None:
            start, begin = self.kinematics.trajectory[self.index].end_state()[0], t0
        else:
            start, begin = after.end_state()[0], max(t0, after.t_end)
        home = direct_trajectory(start, self.spec.goal, p.max_speed, p.max_accel, t0=begin)
        self.kinematics.follow(self.index, home if after is None else then(after, home))

    def fail(self, mode: str = "coast") -> None:
        """Crash: stop sending, receiving and planning. Under ``coast`` the
        controller follows the committed trajectory to rest; under ``brake``
        it stops at a_max from where it is."""
        if not self.alive:
            return
        self.alive = False
        self.crash_mode = mode
        self.table.alive[self.index] = False
        self.radio.set_up(self.index, False)
        self.table.layer[self.index] = self.router.n  # shown as outside radio coverage
        self.table.access[self.index] = NO_ACCESS
        self._published = None
        if self.table.probe is not None:
            self.table.probe()
        if mode == "brake":
            p, v, _ = self.kinematics.state()
            self.kinematics.follow(self.index, braking_trajectory(
                p[self.index], v[self.index], self.spec.params.max_accel, self.env.now))

    def recover(self) -> None:
        """Come back up: rejoin routing with the stamp it had, drive on."""
        if self.alive:
            return
        self.alive = True
        self.table.alive[self.index] = True
        self.radio.set_up(self.index, True)
        self.router.start(self.env.now)
        self._routed([])
        if self.planner is None:
            self._drive_home(self.env.now, after=self.kinematics.trajectory[self.index])

    def run(self, Ts: float, beacon_period: float, Tc: float, depart_at: float = 0.0,
            late: float = 0.0):
        """The robot's processes on its own clock: beacons (half a period
        after the other ticks, so that every robot ranks itself at a round on
        the announcements of half a period earlier), routing ticks, and, from
        ``depart_at``, planning rounds or the `direct` drive. ``late``: see
        ``periodic``."""
        self.router.start(self.env.now)
        self._routed([])
        self.announce(Tc, depart_at)
        self._beacon_period = beacon_period
        self.env.process(periodic(self.env, self.clock, beacon_period, self.send_beacon, 0.5,
                                  late))
        self.env.process(periodic(self.env, self.clock, Ts, self.routing_tick, late=late))
        yield self.env.timeout(max(depart_at - self.env.now, 0.0))
        if self.planner is None:
            if self.alive:
                self._drive_home(self.env.now)
            return
        self.planner.freeze_topology()
        yield from periodic(self.env, self.clock, Tc, self.planner.start_round, late=late)

    def announce(self, Tc: float, depart_at: float) -> None:
        """At switch-on, a planner that needs it tells its neighbours the
        trajectory it is committed to before its first round."""
        if self.planner is not None and hasattr(self.planner, "announce_start"):
            first = math.ceil(self.clock.local(depart_at) / Tc - 1e-9)
            self.planner.announce_start(first)
