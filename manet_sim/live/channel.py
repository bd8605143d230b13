"""The air of live mode, and the robots' sockets.

Every robot has a UDP socket on 127.0.0.1 (port picked by the OS) and sends
each message, encoded by ``core.wire``, to the channel's socket. The channel
decides, with the simulation's own ``world.radio.Radio`` model (range at
send time, delay, jitter, Bernoulli and burst loss, the message log), who
gets it and when, and sends the datagram on to each of those robots' ports
at that time. A robot decodes what it receives and hands it to the same
handlers as in simulation.

Datagrams the channel did not expect (from a port that is not a robot's, or
claiming another sender), that do not decode, or that are too large are
counted and dropped; nothing a datagram holds can stop a robot. A robot
whose socket reports an error is marked failed, and the run goes on.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

import numpy as np

from ..core import wire
from ..world.radio import Radio

HOST = "127.0.0.1"


@dataclass
class LiveStats:
    """What the live medium measured."""

    speed: float
    sent: int = 0               # datagrams robots sent to the channel
    relayed: int = 0            # datagrams the channel sent on to a robot
    received: int = 0           # datagrams robots decoded and handled
    malformed: int = 0          # did not decode (truncated, garbage, wrong version)
    foreign: int = 0            # from a port that is not the channel's or a robot's own
    oversized: int = 0          # over wire.MAX_DATAGRAM (not sent, or dropped on arrival)
    socket_errors: int = 0      # robots whose socket failed (marked failed)
    latency: list = field(default_factory=list)   # s simulated, send to hand-over
    lateness: list = field(default_factory=list)  # s simulated beyond the modelled delay

    def to_dict(self, overruns: int, interrupted: bool) -> dict:
        def pct(xs, q):
            return None if not xs else round(float(np.percentile(xs, q)) * 1000.0, 3)
        return {"speed": self.speed, "interrupted": interrupted, "overruns": overruns,
                "datagrams": {"sent": self.sent, "relayed": self.relayed,
                              "received": self.received},
                "dropped": {"malformed": self.malformed, "foreign": self.foreign,
                            "oversized": self.oversized},
                "socket_errors": self.socket_errors,
                "latency_median_ms": pct(self.latency, 50),
                "latency_p99_ms": pct(self.latency, 99),
                "lateness_median_ms": pct(self.lateness, 50),
                "lateness_p99_ms": pct(self.lateness, 99)}


class SocketRadio(Radio):
    """The world's radio in live mode: a broadcast leaves as a datagram
    from the robot's own socket; ``Radio.transmit`` runs in the channel."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.stats: LiveStats | None = None
        self.endpoints: list[RobotEndpoint] = []
        self.channel_addr: tuple | None = None
        self.index_of: dict = {}
        self.ids: tuple = ()
        self.agents: list = []

    def broadcast(self, sender: int, message) -> None:
        endpoint = self.endpoints[sender] if self.endpoints else None
        if endpoint is None or endpoint.transport is None or endpoint.transport.is_closing():
            return
        try:
            data = wire.encode(message, sender, self.env.now, self.index_of)
        except wire.WireError:
            self.stats.oversized += 1
            return
        self.stats.sent += 1
        endpoint.transport.sendto(data, self.channel_addr)


def _decode(data: bytes, radio: SocketRadio):
    """(header, message), or None for a datagram that does not decode (counted)."""
    try:
        return wire.decode(data, radio.ids)
    except wire.WireError:
        radio.stats.malformed += 1
        return None


class Channel(asyncio.DatagramProtocol):
    def __init__(self, radio: SocketRadio):
        self.radio = radio
        self.transport: asyncio.DatagramTransport | None = None
        self.robot_of: dict[tuple, int] = {}   # (host, port) -> robot index
        self.addr_of: list[tuple] = []         # robot index -> (host, port)

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        radio, stats = self.radio, self.radio.stats
        sender = self.robot_of.get(addr[:2])
        if sender is None:
            stats.foreign += 1
            return
        if len(data) > wire.MAX_DATAGRAM:
            stats.oversized += 1
            return
        decoded = _decode(data, radio)
        if decoded is None:
            return
        head, message = decoded
        if head.sender != sender:
            stats.foreign += 1
            return
        if not radio._up[sender]:
            return  # sent just before its radio went off
        sent = radio.transmit(sender, message)
        if sent is None:
            return
        targets, delays = sent
        now = radio.env.now
        per = np.broadcast_to(np.asarray(delays, dtype=float), (len(targets),)).tolist()
        for j, d in zip(targets, per):
            radio.env.call_at(now + d, self._relay, j, wire.with_delay(data, d))

    def _relay(self, j: int, data: bytes) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.radio.stats.relayed += 1
            self.transport.sendto(data, self.addr_of[j])


class RobotEndpoint(asyncio.DatagramProtocol):
    def __init__(self, index: int, radio: SocketRadio):
        self.index = index
        self.radio = radio
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        radio, stats = self.radio, self.radio.stats
        if addr[:2] != radio.channel_addr[:2]:
            stats.foreign += 1
            return
        decoded = _decode(data, radio)
        if decoded is None:
            return
        head, message = decoded
        now = radio.env.now
        stats.received += 1
        stats.latency.append(now - head.t_send)
        stats.lateness.append(now - head.t_send - head.delay)
        radio.deliver(self.index, message)

    def error_received(self, exc: Exception) -> None:
        self.radio.stats.socket_errors += 1
        agent = self.radio.agents[self.index]
        if agent.alive:
            agent.fail()


async def open_sockets(radio: SocketRadio, n: int) -> Channel:
    """Bind the channel's socket and one per robot, all on loopback."""
    loop = asyncio.get_running_loop()
    _, channel = await loop.create_datagram_endpoint(lambda: Channel(radio),
                                                     local_addr=(HOST, 0))
    radio.channel_addr = channel.transport.get_extra_info("sockname")[:2]
    for i in range(n):
        _, endpoint = await loop.create_datagram_endpoint(lambda i=i: RobotEndpoint(i, radio),
                                                          local_addr=(HOST, 0))
        radio.endpoints.append(endpoint)
        addr = endpoint.transport.get_extra_info("sockname")[:2]
        channel.robot_of[addr] = i
        channel.addr_of.append(addr)
    return channel


async def close_sockets(radio: SocketRadio, channel: Channel) -> None:
    transports = [e.transport for e in radio.endpoints] + [channel.transport]
    for t in transports:
        if t is not None:
            t.close()
    await asyncio.sleep(0)  # let the transports finish closing their sockets
