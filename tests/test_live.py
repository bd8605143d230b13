"""Live mode (manet_sim.live): the simulation's robots on asyncio over UDP
on loopback. Every run here is bounded by a timeout and uses 127.0.0.1 only."""

import asyncio
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import simpy

import manet_sim
import manet_sim.world.safe_planning as sp
from manet_sim.core.safe_round import decide
from manet_sim.live import live
from manet_sim.live.clock import LiveEnv

ROOT = Path(__file__).resolve().parents[1]

SCENARIO_1 = ROOT / "scenarios" / "paper-4-robots.yaml"
LIMIT = 120.0  # s of wall clock any one live run may take here


def run(scenario, speed=4.0, on_start=None):
    async def main():
        return await asyncio.wait_for(live(scenario, speed, on_start), LIMIT)
    return asyncio.run(main())


def scenario_1(**radio):
    sc = manet_sim.load_scenario(SCENARIO_1)
    return dataclasses.replace(sc, radio=dataclasses.replace(sc.radio, **radio)) if radio else sc


def test_scenario_1_live_at_speed_2_is_the_simulated_run_within_5_percent():
    # speed 2, not 4: this machine's speed swings by a factor of two over
    # the day, and at speed 4 in its slow hours the loop's lag (the solves
    # share its one core) goes past the modelled delay, as at speed 8 in
    # docs/live-results.md
    sc = scenario_1()
    simulated = manet_sim.simulate(sc).summary
    got = run(sc, speed=2.0).result.summary
    assert got["feasible"] and got["collisions"] == 0 and got["comm_failure_pct"] == 0.0
    assert abs(got["travel_time_s"] - simulated["travel_time_s"]) <= 0.05 * simulated["travel_time_s"]
    lv = got["live"]
    assert lv["datagrams"]["received"] > 0 and lv["latency_median_ms"] is not None
    assert not lv["interrupted"] and sum(lv["dropped"].values()) == 0


def test_scenario_1_live_with_20_percent_loss_has_no_collision():
    got = run(scenario_1(loss=0.2)).result.summary
    assert got["collisions"] == 0
    assert got["messages_lost"] > 0


def test_foreign_truncated_and_garbage_datagrams_are_dropped_and_counted():
    sent = {}

    def inject(world, channel):
        radio = world.radio
        loop = asyncio.get_running_loop()

        async def stray():
            # from a socket that is not a robot's: to the channel and to a robot
            out, _ = await loop.create_datagram_endpoint(asyncio.DatagramProtocol,
                                                         local_addr=("127.0.0.1", 0))
            out.sendto(b"hello", radio.channel_addr)
            out.sendto(b"hello", channel.addr_of[1])
            await asyncio.sleep(0.05)
            out.close()
            robot = radio.endpoints[0].transport
            robot.sendto(b"\x00" * 40, radio.channel_addr)             # garbage, from robot 1
            robot.sendto(b"MS\x01\x01\x00", radio.channel_addr)        # truncated header
            channel.transport.sendto(b"MS" + b"\xff" * 30, channel.addr_of[2])  # garbage to robot 3
            robot.sendto(b"\x00" * 9000, radio.channel_addr)           # oversized
            sent["done"] = True

        loop.create_task(stray())

    got = run(scenario_1(), on_start=inject).result.summary
    assert sent.get("done")
    dropped = got["live"]["dropped"]
    assert dropped == {"malformed": 3, "foreign": 2, "oversized": 1}
    assert got["feasible"] and got["collisions"] == 0  # and nobody stopped


def test_a_robot_whose_socket_fails_is_marked_failed_and_the_run_goes_on():
    def break_robot_3(world, channel):
        world.env.call_at(2.0, world.radio.endpoints[2].error_received, OSError("broken"))

    got = run(scenario_1(), on_start=break_robot_3).result.summary
    assert got["robots_failed"] == [3]
    assert got["live"]["socket_errors"] == 1
    assert got["collisions"] == 0
    assert got["t_end"] > 5.0


def _open_fds() -> set:
    return set(os.listdir("/proc/self/fd"))


def test_nothing_is_left_behind_after_a_run_or_a_cancelled_one():
    before = _open_fds()
    leftovers = []

    async def main(cancel_after):
        task = asyncio.ensure_future(live(scenario_1(), 4.0))
        if cancel_after is not None:
            await asyncio.sleep(cancel_after)
            task.cancel()  # what asyncio.run does on Ctrl-C
        done = await asyncio.wait_for(task, LIMIT)
        await asyncio.sleep(0)
        leftovers.append([t for t in asyncio.all_tasks() if t is not asyncio.current_task()])
        return done

    finished = asyncio.run(main(None))
    stopped = asyncio.run(main(0.8))
    assert not finished.interrupted and stopped.interrupted
    assert stopped.result.trace.t[-1] < finished.result.trace.t[-1]
    assert leftovers == [[], []]
    assert _open_fds() == before


def test_ctrl_c_writes_the_outputs_and_exits_130(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "manet_sim", "live", str(SCENARIO_1),
                             "--speed", "1", "--out", str(out), "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + LIMIT
        while not out.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)  # the folder is made just before the run starts
        time.sleep(1.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=LIMIT)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["live"]["interrupted"] is True
    assert (out / "trajectories.csv").exists() and (out / "rounds.csv").exists()
    assert "Traceback" not in err


def test_the_round_kernel_decides_the_same_under_simpy_and_under_asyncio(monkeypatch):
    recorded = []
    original = sp.decide

    def keep(inp):
        out = original(inp)
        if len(recorded) < 40:
            recorded.append((inp, out))
        return out

    monkeypatch.setattr(sp, "decide", keep)
    manet_sim.simulate(scenario_1())
    assert len(recorded) == 40

    def decide_all(env, inputs):
        out = []
        for inp in inputs:
            yield env.timeout(0.001)
            out.append(decide(inp))
        return out

    inputs = [inp for inp, _ in recorded]
    env = simpy.Environment()
    under_simpy = env.process(decide_all(env, inputs))
    env.run()

    async def main():
        env = LiveEnv(asyncio.get_running_loop(), speed=10.0)
        proc = env.process(decide_all(env, inputs))
        await env.until(proc)
        env.close()
        return proc.value

    under_asyncio = asyncio.run(main())
    for (_, first), a, b in zip(recorded, under_simpy.value, under_asyncio):
        for d in (a, b):
            assert d.status == first.status and d.near == first.near
            assert np.array_equal(d.trajectory.coefs, first.trajectory.coefs)
            assert np.array_equal(d.trajectory.breaks, first.trajectory.breaks)
    assert {d.status for d in under_asyncio} >= {"ok"}
