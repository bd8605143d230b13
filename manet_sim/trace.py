"""What a run leaves behind: sampled robot states and every message.

Plain data, filled by the world and read by the metrics and the report. A
Trace can also be built by hand, which is how the metric tests work.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NO_LAYER = -1   # no routing state (yet)
NO_ACCESS = -1  # no access robot


class MessageLog:
    """Every broadcast, stored as one record with arrays for its receivers.

    One record per broadcast keeps the radio's hot path to a single append;
    ``rows`` expands the records into one row per (message, receiver).
    """

    def __init__(self):
        # (t_send, src, kind, receivers, delays (scalar or per receiver), lost mask or None)
        self._records: list[tuple] = []
        self.payloads: list = []  # the message of each record, same order

    def record(self, t: float, src: int, message, receivers: np.ndarray, delays, lost) -> None:
        self._records.append((t, src, message.KIND, receivers, delays, lost))
        self.payloads.append(message)

    def __len__(self) -> int:
        return len(self._records)

    def items(self):
        """(t_send, src, message, receivers, delays, lost) per broadcast, in
        send order; ``delays`` is one number or one per receiver, ``lost``
        None or a mask over the receivers."""
        for (t, src, _, rec, delays, lost), message in zip(self._records, self.payloads):
            yield t, src, message, rec, delays, lost

    def broadcasts(self):
        """(id, t_send, src, message) per broadcast, in send order."""
        for m, ((t, src, *_), message) in enumerate(zip(self._records, self.payloads)):
            yield m, t, src, message

    def rows(self):
        """(id, t_send, t_deliver, kind, src, dst, lost) per receiver; a broadcast
        that nobody was in range of yields one row with dst None."""
        for m, (t, src, kind, rec, delays, lost) in enumerate(self._records):
            if len(rec) == 0:
                yield m, t, None, kind, src, None, False
                continue
            d = np.broadcast_to(np.asarray(delays, dtype=float), rec.shape)
            lo = np.zeros(rec.shape, bool) if lost is None else lost
            for j, dj, lj in zip(rec.tolist(), d.tolist(), lo.tolist()):
                yield m, t, t + dj, kind, src, j, lj

    def counts(self, t_end: float) -> dict[str, dict[str, int]]:
        """Per kind: broadcasts sent, receptions delivered by t_end, lost, and
        still in flight at t_end."""
        out: dict[str, dict[str, int]] = {}
        for t, _, kind, rec, delays, lost in self._records:
            c = out.setdefault(kind, {"sent": 0, "delivered": 0, "lost": 0, "in_flight": 0})
            c["sent"] += 1
            n = len(rec)
            if n == 0:
                continue
            if lost is None and np.ndim(delays) == 0:  # the common case, without arrays
                if t + float(delays) <= t_end:
                    c["delivered"] += n
                else:
                    c["in_flight"] += n
                continue
            arrive = t + np.broadcast_to(np.asarray(delays, dtype=float), rec.shape)
            ok = np.ones(rec.shape, bool) if lost is None else ~lost
            c["lost"] += int(n - ok.sum())
            c["delivered"] += int(np.count_nonzero(ok & (arrive <= t_end)))
            c["in_flight"] += int(np.count_nonzero(ok & (arrive > t_end)))
        return dict(sorted(out.items()))


class RoundLog:
    """One row per planning round of one robot (what rounds.csv holds)."""

    COLUMNS = ("robot", "round", "t_start", "t_ready", "status", "waited", "missing",
               "solve_ms", "iterations", "violation", "avoid", "near", "overrun",
               "waited_ids", "missing_ids", "avoided_ids", "near_ids")

    def __init__(self):
        self.rows: list[tuple] = []
        self.resent = 0  # PLANs sent again because a neighbour's PLAN showed it lacked them
        self.relayed = 0  # neighbours' PLANs sent on: their mid copy, or all of a round, missing
        self.revised = 0  # decisions revised before the commit on a plan sent on late
        self.plans: list[tuple] = []  # (robot, round, trajectory followed from that round)

    def plan(self, robot: int, round_: int, trajectory) -> None:
        """The trajectory robot ``robot`` follows after round ``round_`` (plans.csv)."""
        self.plans.append((robot, round_, trajectory))

    def record(self, robot: int, round_: int, t_start: float, t_ready: float, status: str,
               waited: int, missing: int, seconds: float, iterations: int, violation: float,
               avoid: int, near: int, overrun: int = 0, ids: tuple = ((), (), (), ())) -> None:
        """``status``: ok, relaxed (staying in range was impossible), fallback
        (nothing feasible; a plan better than the old tail was followed),
        braking (nothing feasible; stopping at once was best) or failed (the
        old tail was kept); under ``safe`` also kept (no plan met every row),
        blocked (a neighbour's plan was missing) and rest (at rest at the
        goal: the committed trajectory kept, nothing solved). ``overrun``: 1 when the decision came after the
        round's commit instant (only in live mode, where a solve takes real
        time) and the committed trajectory was kept instead. ``ids``: the
        robots (indices) waited for, missing, avoided and stayed near."""
        self.rows.append((robot, round_, t_start, t_ready, status, waited,
                          missing, 1000.0 * seconds, iterations, violation, avoid, near,
                          overrun, tuple(tuple(int(j) for j in group) for group in ids)))

    def solver_stats(self) -> dict:
        """solves (rounds that solved: all but ``rest``), median and p90 solve
        time of those (ms, wall clock), failures (no plan met every
        constraint: every status but ok and rest), relaxed rounds,
        stale rounds (a predecessor's plan for the round never came), and
        PLANs resent (``safe``: answers to neighbours that lacked one) and
        relayed (``safe``: neighbours' plans sent on when their mid copy, or
        everything for a round, did not come although they should have been
        heard) and revised (``safe``: decisions changed before the commit
        instant on such a plan)."""
        sent = {"resent": self.resent, "relayed": self.relayed, "revised": self.revised}
        if not self.rows:
            return {"solves": 0, "median_ms": None, "p90_ms": None, "failures": 0,
                    "relaxed": 0, "stale_rounds": 0, "max_violation": None, **sent}
        solved = [r for r in self.rows if r[4] != "rest"]  # a resting robot solves nothing
        ms = np.array([r[7] for r in solved])
        return {"solves": len(solved),
                "median_ms": round(float(np.median(ms)), 3) if solved else None,
                "p90_ms": round(float(np.percentile(ms, 90)), 3) if solved else None,
                "failures": sum(r[4] not in ("ok", "rest") for r in self.rows),
                "relaxed": sum(r[4] == "relaxed" for r in self.rows),
                "stale_rounds": sum(r[6] > 0 for r in self.rows),
                "max_violation": float(max(r[9] for r in self.rows)), **sent}


@dataclass
class Trace:
    """Samples of every robot at times ``t`` (K,), indices into ``ids``.

    ``pos``, ``vel``, ``acc``: (K, N, 2); ``layer``, ``access``: (K, N) ints
    (layer N when disconnected, NO_LAYER where a trace has no routing at all,
    NO_ACCESS for no access robot); ``stamp``: (K, N, 3) routing stamps
    (term, update, precedence), -1 before any update;
    ``alive``: (K, N) bools; ``leader``: (K,) index of the acting leader.
    The per-robot constants the metrics need travel with the samples.
    """

    ids: tuple
    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    layer: np.ndarray
    access: np.ndarray
    stamp: np.ndarray
    alive: np.ndarray
    leader: np.ndarray
    goal: np.ndarray        # (N, 2)
    radius: np.ndarray      # (N,)
    comm_range: np.ndarray  # (N,)
    max_speed: np.ndarray   # (N,)
    max_accel: np.ndarray   # (N,)
    goal_tolerance: float
    t_max: float
    messages: MessageLog = field(default_factory=MessageLog)
    rounds: RoundLog = field(default_factory=RoundLog)

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    @property
    def update(self) -> np.ndarray:
        """(K, N) the routing update each robot holds (-1 before any)."""
        return self.stamp[..., 1]


class TraceRecorder:
    """Collects samples during a run and freezes them into a Trace."""

    def __init__(self, n: int):
        self.n = n
        self._t: list[float] = []
        self._pos: list[np.ndarray] = []
        self._vel: list[np.ndarray] = []
        self._acc: list[np.ndarray] = []
        self._layer: list[np.ndarray] = []
        self._access: list[np.ndarray] = []
        self._stamp: list[np.ndarray] = []
        self._alive: list[np.ndarray] = []
        self._leader: list[int] = []
        self.messages = MessageLog()
        self.rounds = RoundLog()

    def sample(self, t, pos, vel, acc, layer, access, stamp, alive, leader: int) -> None:
        self._t.append(t)
        self._pos.append(np.array(pos))
        self._vel.append(np.array(vel))
        self._acc.append(np.array(acc))
        self._layer.append(np.array(layer, dtype=np.int64))
        self._access.append(np.array(access, dtype=np.int64))
        self._stamp.append(np.array(stamp, dtype=np.int64))
        self._alive.append(np.array(alive, dtype=bool))
        self._leader.append(leader)

    def freeze(self, **constants) -> Trace:
        return Trace(t=np.array(self._t), pos=np.stack(self._pos), vel=np.stack(self._vel),
                     acc=np.stack(self._acc), layer=np.stack(self._layer),
                     access=np.stack(self._access), stamp=np.stack(self._stamp),
                     alive=np.stack(self._alive), leader=np.array(self._leader),
                     messages=self.messages, rounds=self.rounds, **constants)
