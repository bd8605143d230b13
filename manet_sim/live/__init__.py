"""Live mode: the world's robots on asyncio, talking over UDP on loopback
in scaled wall-clock time (``manet-sim live``). The robots, the routing and
the planners are the simulation's own; only the clock and the medium are
live (``clock.LiveEnv``, ``channel``)."""

from .channel import LiveStats
from .run import LiveRun, live, run_live

__all__ = ["LiveRun", "LiveStats", "live", "run_live"]
