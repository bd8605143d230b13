"""The wire format's codec against msgspec's msgpack, on the same PLAN.

    python benchmarks/wire_codec.py [--count 20000]

Encodes and decodes a 16-robot team's PLAN (8 segments, 4 ids in holds)
with ``core.wire`` (``struct``) and with an equivalent array-like
``msgspec.Struct`` in msgpack (``pip install -e '.[bench]'``), back to a
``Plan`` either way; prints microseconds per round trip and datagram size.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from manet_sim.core import wire
from manet_sim.core.messages import Plan
from manet_sim.core.trajectory import Trajectory


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20000)
    args = parser.parse_args(argv)
    ids = tuple(range(1, 17))
    index = {r: i for i, r in enumerate(ids)}
    traj = Trajectory(np.arange(9) * 0.25, np.random.default_rng(0).normal(size=(8, 4, 2)))
    plan = Plan(3, 12, traj, False, 2, (1, 2, 4, 5))

    def with_struct():
        data = wire.encode(plan, 2, 1.5, index)
        return wire.decode(data, ids)[1], len(data)

    codecs = {"struct (core/wire)": with_struct}
    try:
        import msgspec

        class Packed(msgspec.Struct, array_like=True):
            sender: int
            t_send: float
            robot: int
            round: int
            distress: bool
            near: int
            holds: list
            breaks: bytes
            coefs: bytes

        encoder, decoder = msgspec.msgpack.Encoder(), msgspec.msgpack.Decoder(Packed)

        def with_msgspec():
            data = encoder.encode(Packed(2, 1.5, index[plan.robot], plan.round, plan.distress,
                                         index[plan.near], [index[h] for h in plan.holds],
                                         traj.breaks.tobytes(), traj.coefs.tobytes()))
            p = decoder.decode(data)
            back = Plan(ids[p.robot], p.round, Trajectory(
                np.frombuffer(p.breaks), np.frombuffer(p.coefs).reshape(-1, 4, 2)),
                p.distress, ids[p.near], tuple(ids[i] for i in p.holds))
            return back, len(data)

        codecs["msgspec msgpack"] = with_msgspec
    except ImportError:
        print("msgspec is not installed: pip install -e '.[bench]'")
    for name, fn in codecs.items():
        back, size = fn()
        assert np.array_equal(back.trajectory.coefs, traj.coefs) and back.holds == plan.holds
        started = time.perf_counter()
        for _ in range(args.count):
            fn()
        per = (time.perf_counter() - started) / args.count * 1e6
        print(f"{name:20s} {per:6.1f} us per PLAN encode + decode, {size} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
