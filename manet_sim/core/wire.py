"""The wire format of live mode: one message per UDP datagram (docs/wire.md).

A datagram is a fixed header and a payload, big-endian, packed with
``struct``:

    header  magic "MS" | version u8 | type u8 | payload length u16 |
            sender index u16 | t_send f64 | delay f32           (20 bytes)
    BEACON  robot u16 | seq i32 | layer i16 | neighbours u16 | has position u8 | x f64 | y f64 |
            heard count i16 | heard u16 each
    SYNC    term i32 | update i32 | precedence i32 | leader u16 | layer i32 | sender u16
    PLAN    robot u16 | round i32 | flags u8 (1 distress, 2 stalled, 4 relayed, 8 revised,
            16 goal, 32 walled) | near i16 | holds count i16 | holds u16 each |
            segments u16 | breaks f64 (segments + 1) | coefficients f64 (segments x 4 x 2) |
            with flag 16: goal x f64 | y f64

Robots are named by their index in the scenario's team (which every robot
knows), -1 standing for "none". ``t_send`` is the sender's clock reading in
simulated seconds; ``delay`` is 0 from a robot and the modelled delay once
the channel relays it. A plan's coefficients travel as float64, so a
received trajectory is the sent one bit for bit.

``decode`` raises ``WireError`` for anything that is not a well-formed
datagram of this version; the receiver counts it and drops it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .messages import Beacon, Plan
from .routing import Sync
from .trajectory import Trajectory

MAGIC = b"MS"
VERSION = 1
MAX_DATAGRAM = 8192  # bytes; a larger datagram is refused by the sender and dropped on arrival
HEADER = struct.Struct("!2sBBHHdf")
TYPES = {Beacon: 1, Sync: 2, Plan: 3}
_BEACON = struct.Struct("!HihHBdd")
_SYNC = struct.Struct("!iiiHiH")
_PLAN = struct.Struct("!HiBh")  # then the holds: count i16 and ids
_GOAL = struct.Struct("!dd")  # a PLAN's goal, last, when flag 16 is set
_NONE = -1


class WireError(ValueError):
    """A datagram that is not a well-formed message of this version."""


@dataclass(frozen=True)
class Header:
    kind: int
    sender: int
    t_send: float
    delay: float


def encode(message, sender: int, t_send: float, index_of: dict, delay: float = 0.0) -> bytes:
    """The datagram of ``message`` sent by robot ``sender`` (an index) at
    ``t_send``; ``index_of`` maps robot ids to indices."""
    payload = _payload(message, index_of)
    kind = TYPES[type(message)]
    data = HEADER.pack(MAGIC, VERSION, kind, len(payload), sender, t_send, delay) + payload
    if len(data) > MAX_DATAGRAM:
        raise WireError(f"{message.KIND} of {len(data)} bytes is over {MAX_DATAGRAM}")
    return data


def with_delay(data: bytes, delay: float) -> bytes:
    """The same datagram with the header's delay field set (by the channel)."""
    head = HEADER.unpack_from(data)
    return HEADER.pack(*head[:-1], delay) + data[HEADER.size:]


def header(data: bytes) -> Header:
    if len(data) > MAX_DATAGRAM:
        raise WireError(f"datagram of {len(data)} bytes is over {MAX_DATAGRAM}")
    if len(data) < HEADER.size:
        raise WireError(f"datagram of {len(data)} bytes is shorter than the header")
    magic, version, kind, length, sender, t_send, delay = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise WireError("not a manet-sim datagram")
    if version != VERSION:
        raise WireError(f"version {version}, expected {VERSION}")
    if kind not in _DECODERS:
        raise WireError(f"unknown message type {kind}")
    if length != len(data) - HEADER.size:
        raise WireError(f"payload of {len(data) - HEADER.size} bytes, header says {length}")
    if not (np.isfinite(t_send) and np.isfinite(delay)):
        raise WireError("time fields are not finite")
    return Header(kind, sender, t_send, delay)


def decode(data: bytes, ids: tuple) -> tuple[Header, object]:
    """The header and the message of a datagram; ``ids`` is the team, by index."""
    head = header(data)
    if head.sender >= len(ids):
        raise WireError(f"sender {head.sender} is not in the team")
    try:
        return head, _DECODERS[head.kind](memoryview(data)[HEADER.size:], ids)
    except (struct.error, IndexError, ValueError) as exc:
        if isinstance(exc, WireError):
            raise
        raise WireError(f"malformed payload: {exc}") from None


def _index(rid, index_of: dict) -> int:
    return _NONE if rid is None else index_of[rid]


def _robot(i: int, ids: tuple):
    if i == _NONE:
        return None
    if not 0 <= i < len(ids):
        raise WireError(f"robot {i} is not in the team")
    return ids[i]


def _payload(message, index_of: dict) -> bytes:
    if isinstance(message, Beacon):
        pos = message.position
        return _BEACON.pack(index_of[message.robot], message.seq,
                            _NONE if message.layer is None else message.layer,
                            message.neighbours, pos is not None,
                            *(pos if pos is not None else (0.0, 0.0))) + \
            _ids(message.heard, index_of)
    if isinstance(message, Sync):
        return _SYNC.pack(message.term, message.update, message.precedence,
                          index_of[message.leader], message.layer, index_of[message.sender])
    if isinstance(message, Plan):
        traj = message.trajectory
        holds = message.holds
        flags = int(message.distress) | 2 * int(message.stalled) | 4 * int(message.relayed) | \
            8 * int(message.revised) | 16 * int(message.goal is not None) | \
            32 * int(message.walled)
        head = _PLAN.pack(index_of[message.robot], message.round, flags,
                          _index(message.near, index_of))
        held = _ids(holds, index_of)
        m = len(traj.coefs)
        body = struct.pack("!H", m) + np.asarray(traj.breaks, ">f8").tobytes() + \
            np.asarray(traj.coefs, ">f8").tobytes()
        goal = b"" if message.goal is None else _GOAL.pack(*message.goal)
        return head + held + body + goal
    raise TypeError(f"no wire format for {type(message).__name__}")


def _ids(robots: tuple | None, index_of: dict) -> bytes:
    """A count (-1 for None) and the robots' indices."""
    if robots is None:
        return struct.pack("!h", _NONE)
    return struct.pack(f"!h{len(robots)}H", len(robots), *(index_of[r] for r in robots))


def _read_ids(buf: memoryview, at: int, ids: tuple) -> tuple[tuple | None, int]:
    (count,) = struct.unpack_from("!h", buf, at)
    at += 2
    if count == _NONE:
        return None, at
    if count < 0:
        raise WireError(f"robot count {count}")
    return tuple(_robot(i, ids) for i in struct.unpack_from(f"!{count}H", buf, at)), at + 2 * count


def _beacon(buf: memoryview, ids: tuple) -> Beacon:
    robot, seq, layer, neighbours, has_pos, x, y = _BEACON.unpack_from(buf)
    if has_pos > 1:
        raise WireError("BEACON position flag is not 0 or 1")
    heard, at = _read_ids(buf, _BEACON.size, ids)
    if at != len(buf):
        raise WireError(f"BEACON payload of {len(buf)} bytes, expected {at}")
    return Beacon(_robot(robot, ids), seq, None if layer == _NONE else layer, neighbours,
                  (x, y) if has_pos else None, heard)


def _sync(buf: memoryview, ids: tuple) -> Sync:
    if len(buf) != _SYNC.size:
        raise WireError(f"SYNC payload of {len(buf)} bytes, expected {_SYNC.size}")
    term, update, precedence, leader, layer, sender = _SYNC.unpack(buf)
    return Sync(term, update, precedence, _robot(leader, ids), layer, _robot(sender, ids))


def _plan(buf: memoryview, ids: tuple) -> Plan:
    robot, round_, flags, near = _PLAN.unpack_from(buf)
    if flags > 63:
        raise WireError(f"PLAN flags {flags}: only 1 (distress), 2 (stalled), 4 (relayed), "
                        "8 (revised), 16 (goal) and 32 (walled) are defined")
    holds, at = _read_ids(buf, _PLAN.size, ids)
    (m,) = struct.unpack_from("!H", buf, at)
    at += 2
    goal_at = at + 8 * (m + 1) + 64 * m
    if m < 1 or len(buf) != goal_at + (_GOAL.size if flags & 16 else 0):
        raise WireError(f"PLAN of {m} segments does not fill its {len(buf)} bytes")
    breaks = np.frombuffer(buf, ">f8", m + 1, at).astype(float)
    coefs = np.frombuffer(buf, ">f8", 8 * m, at + 8 * (m + 1)).astype(float).reshape(m, 4, 2)
    if not (np.all(np.isfinite(breaks)) and np.all(np.isfinite(coefs))):
        raise WireError("PLAN trajectory is not finite")
    goal = _GOAL.unpack_from(buf, goal_at) if flags & 16 else None
    if goal is not None and not all(np.isfinite(goal)):
        raise WireError("PLAN goal is not finite")
    return Plan(_robot(robot, ids), round_, Trajectory(breaks, coefs), bool(flags & 1),
                _robot(near, ids), holds, bool(flags & 2), bool(flags & 4), bool(flags & 8),
                goal, bool(flags & 32))


_DECODERS = {1: _beacon, 2: _sync, 3: _plan}
