"""Independent random streams, one per subsystem, derived from the run's seed.

A stream is named (``"radio.delay"``, ``"radio.loss"``, ...): adding a new
subsystem never shifts the numbers another one draws.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of subsystem ``name`` for a run with master ``seed``."""
    key = zlib.crc32(name.encode("utf-8"))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key,)))
