"""The routing protocol of the paper's §4 (Algorithms 1–2) as a pure state machine.

No simpy and no clock of its own: the world hands it events with the current
time ("leader tick k", "SYNC received", "your deadline has come", "you are
the leader now") and it returns the SYNC messages to broadcast. After each
call, ``deadline`` says when the world should call ``on_deadline`` next.

The paper's rule, for a robot with database (Update, Layer, Access):

* the leader, at every t = k·Ts, sets Update = k+1 and broadcasts
  SYNC(k+1, Layer+1, leader), its own layer being 0;
* a robot receiving SYNC(u, l, s) with a new update adopts it
  (Layer = l, Access = s, Update = u) and rebroadcasts SYNC(u, l+1, self).

Choices made here, where the paper is silent:

* **Only strictly newer updates are adopted.** The paper writes
  "u != Update"; under its assumption (every copy of a round arrives before
  the next round starts) the two rules agree. With delays and losses a stale
  copy can arrive late, and adopting it could close a loop. Adopting only
  newer stamps makes every robot's stamp non-decreasing, and along an access
  edge n -> a the stamp of a is at least that of n (with a smaller layer when
  equal), so the access graph is loop-free at every instant.
* **Stamps** are (term, update, -precedence), compared in that order. A
  term begins with a scheduled leader change: the new leader is the term's
  *designated* leader (precedence 0). The mission starts in term 0 with the
  scenario's leader. A leader that hears a newer stamp steps down and adopts
  it.
* **Disconnection by own timer.** A robot that has adopted no new update for
  ``timeout`` · Ts has missed a whole round: it has no access robot and shows
  layer N (N = team size), the paper's "outside radio coverage".
* **Succession without an oracle.** Every robot knows the team's order (the
  scenario's robot list). Counting on from the term's designated leader, the
  robot j places further is successor j. A robot that has adopted nothing
  new for (``election`` + j − 1) · Ts, the last leader it knew having
  precedence p, expects successor p + j to lead. If that is itself and it has
  heard a beacon from another robot meanwhile (a robot alone never elects
  itself), it leads at once with precedence p + j in the same term and floods
  a SYNC. Its updates are newer than anything its team still holds, so they
  are adopted; when it meets the designated leader again, the designated
  leader's SYNC of the same round outranks its own and it steps down. A
  failed leader that recovers therefore leads again.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from .messages import RobotId


@dataclass(frozen=True, slots=True)
class Sync:
    """SYNC(update, layer, sender), with the term, leader and precedence it
    belongs to. ``layer`` is the layer a receiver takes: the sender's + 1."""

    KIND = "SYNC"
    term: int
    update: int
    precedence: int   # the leader's place after the term's designated leader
    leader: RobotId
    layer: int
    sender: RobotId

    @property
    def stamp(self) -> tuple[int, int, int]:
        return (self.term, self.update, -self.precedence)


NOTHING: tuple = ()  # what an event that sends nothing returns


@lru_cache(maxsize=8)
def _ranks(order: tuple) -> dict:
    """Each robot's place in the team order. Every router of a team shares
    this one table (a team of n robots would otherwise hold n^2 entries)."""
    return {rid: i for i, rid in enumerate(order)}


class Router:
    """One robot's routing database and the rules that change it."""

    def __init__(self, me: RobotId, order: tuple, leader: RobotId, Ts: float,
                 timeout: float = 1.5, election: float = 2.0):
        self.order = tuple(order)
        self._rank = _ranks(self.order)  # one table for the whole team: read only
        if me not in self._rank or leader not in self._rank:
            raise ValueError("the robot and the leader must both be in the team order")
        if not election > timeout > 0:
            raise ValueError("need election > timeout > 0")
        self.me = me
        self.n = len(self.order)
        self.Ts, self.timeout, self.election = Ts, timeout, election
        # the database; the mission's first leader is known to every robot
        self.term: int | None = None
        self.update: int | None = None
        self.precedence = 0
        self.leader: RobotId = leader
        self.layer = self.n
        self.access: RobotId | None = None
        self.last_access: RobotId | None = None  # the access robot before a timeout
        self.relays: dict = {}  # robot -> its layer: others that relayed the current update
        self.last_relays: dict = {}  # the same for the update before
        self.is_leader = False
        self.connected = False
        self.deadline: float | None = None
        self._heard_at: float | None = None  # when the current stamp was adopted
        self._passed = 0  # successors passed over since then
        if me == leader:
            self._lead(term=0, precedence=0, update=-1)  # its first tick brings update 0

    @property
    def heard_at(self) -> float | None:
        """When the current stamp was adopted (or the robot switched on)."""
        return self._heard_at

    def known_relays(self) -> dict:
        """Robots that relayed this update or the one before to this robot,
        other than its access robot, with the layer each relayed from."""
        out = {m: layer for m, layer in self.last_relays.items() if m != self.access}
        out.update(self.relays)
        return out

    def stamp(self) -> tuple[int, int, int] | None:
        """The comparable stamp of the current update (None before any)."""
        if self.term is None:
            return None
        return (self.term, self.update, -self.precedence)

    # --- events -------------------------------------------------------------

    def leader_tick(self, k: int, now: float) -> "list[Sync] | tuple[()]":
        """The leader's Ts-periodic tick k: Update = k+1, broadcast (Algorithm 1)."""
        if not self.is_leader:
            return NOTHING
        self.update = max(k + 1, self.update + 1)
        return [self._own_sync()]

    def on_sync(self, msg: Sync, now: float) -> "list[Sync] | tuple[()]":
        """Algorithm 2: adopt a newer update and rebroadcast it; ignore the rest."""
        term = self.term
        if term is not None:  # the common case first, kept short: a copy of what it has
            if msg.term < term:
                return NOTHING
            if msg.term == term:
                if msg.update < self.update:
                    return NOTHING
                if msg.update == self.update:
                    if msg.precedence > self.precedence:
                        return NOTHING
                    if msg.precedence == self.precedence:
                        if msg.sender != self.access:  # note who else can relay it
                            self.relays[msg.sender] = msg.layer - 1
                        return NOTHING
        if msg.sender == self.me or msg.leader not in self._rank:
            return NOTHING
        if self.is_leader and self.precedence == 0 and msg.term == term:
            # A successor led while this, the term's designated leader, was
            # down: catch up with its count and go on leading; the next tick
            # floods the same round with precedence 0, which outranks it.
            self.update = max(self.update, msg.update)
            return NOTHING
        self.is_leader = False
        self.term, self.update, self.precedence = msg.term, msg.update, msg.precedence
        self.leader, self.layer, self.access = msg.leader, msg.layer, msg.sender
        self.last_access = None
        self.last_relays, self.relays = self.relays, {}
        self.connected = True
        self._heard_at, self._passed = now, 0
        self._schedule()
        return [Sync(msg.term, msg.update, msg.precedence, msg.leader, msg.layer + 1, self.me)]

    def on_deadline(self, now: float, peers_heard: int = 1) -> "list[Sync] | tuple[()]":
        """The robot's own timer: declare itself disconnected, then pass the
        leadership down the team's order until someone holds it.

        ``peers_heard``: how many other robots this robot has heard a beacon
        from lately (since it last adopted an update, and recently enough
        that they are still around).
        """
        if self.deadline is None or now < self.deadline - 1e-9 or self.is_leader:
            return NOTHING
        if self.connected:
            self.connected = False
            self.last_access = self.access
            self.layer, self.access = self.n, None
            self.relays, self.last_relays = {}, {}
            self._schedule()
            return NOTHING
        self._passed += 1
        precedence = self.precedence + self._passed
        designated = self._rank[self.leader] - self.precedence
        if self.order[(designated + precedence) % self.n] == self.me and peers_heard > 0:
            self._lead(term=self.term or 0, precedence=precedence, update=(self.update or 0) + 1)
            return [self._own_sync()]
        if precedence < self.n - 1:
            self._schedule()
        else:
            self.deadline = None
        return NOTHING

    def become_leader(self, now: float) -> "list[Sync] | tuple[()]":
        """A scheduled leader change: this robot leads a new term from now on."""
        if self.is_leader and self.precedence == 0:
            return NOTHING
        self._lead(term=(self.term or 0) + 1, precedence=0, update=(self.update or 0) + 1)
        return [self._own_sync()]

    def start(self, now: float) -> None:
        """Switch on (at the start, or on recovery from a failure): a follower
        counts itself disconnected and arms its timer from now. The stamp is
        kept, so nothing older than what the robot knew is adopted again."""
        if self.is_leader:
            return
        self.connected = False
        self.layer, self.access = self.n, None
        self.relays, self.last_relays = {}, {}
        self._heard_at, self._passed = now, 0
        self._schedule()

    # --- internals --------------------------------------------------------------

    def _own_sync(self) -> Sync:
        return Sync(self.term, self.update, self.precedence, self.me, 1, self.me)

    def _lead(self, term: int, precedence: int, update: int) -> None:
        self.is_leader = self.connected = True
        self.term, self.update, self.precedence, self.leader = term, update, precedence, self.me
        self.layer, self.access = 0, None
        self.relays, self.last_relays = {}, {}
        self._passed = 0
        self.deadline = None

    def _schedule(self) -> None:
        if self.connected:
            self.deadline = self._heard_at + self.timeout * self.Ts
        else:
            self.deadline = self._heard_at + (self.election + self._passed) * self.Ts
