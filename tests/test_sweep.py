"""Sweeps (SPEC §7): expansion, seeds, executors, resuming, aggregation."""

import concurrent.futures as cf
import json
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from manet_sim import load_scenario
from manet_sim import sweep as sw
from manet_sim.scenario import ScenarioError
from manet_sim.scenario.sweep_file import derive_seed, load_sweep, run_id

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"

SPEC_EXAMPLE = """\
base: paper-4-robots.yaml          # relative to the sweep file
seeds: 3                           # a count, or a list of seeds
grid:                              # cartesian product of dotted-key overrides
  time.Ts: [0.25, 0.5, 1.0]
  robot_defaults.comm_range: [2.5, 3.0]
  algorithm: [collision-only, adaptive]
"""

REDUCED = """\
base: paper-4-robots.yaml
seeds: 2
grid:
  time.Ts: [0.5, 1.0]
  robot_defaults.comm_range: [3.0]
  algorithm: [direct, collision-only]
"""

TIMING = ("median_ms", "p90_ms")


def sweep_file(tmp_path, text, name="sweep.yaml"):
    shutil.copy(PAPER_4, tmp_path / "paper-4-robots.yaml")
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "manet_sim", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or ROOT, timeout=timeout)


def without_timing(summary):
    s = json.loads(json.dumps(summary))
    for k in TIMING:
        s["solver"].pop(k, None)
    return s


def records(out):
    lines = (out / "results.jsonl").read_text().splitlines()
    return {r["run_id"]: r for r in map(json.loads, lines)}, len(lines)


def test_the_spec_example_loads_unchanged_with_one_run_per_combination_and_seed(tmp_path):
    spec = load_sweep(str(sweep_file(tmp_path, SPEC_EXAMPLE)))
    assert len(spec.runs) == 3 * 2 * 2 * 3
    assert spec.keys == ("time.Ts", "robot_defaults.comm_range", "algorithm")
    assert len({r.run_id for r in spec.runs}) == len(spec.runs)
    run = spec.runs[0]
    assert run.params == {"time.Ts": 0.25, "robot_defaults.comm_range": 2.5,
                          "algorithm": "collision-only"}
    assert run.data["time"]["Ts"] == 0.25 and run.data["robot_defaults"]["comm_range"] == 2.5


def test_reduced_sweep_on_local_processes_writes_every_run_with_derived_seeds(tmp_path):
    path = sweep_file(tmp_path, REDUCED)
    out = tmp_path / "out"
    proc = cli("sweep", path, "--out", out, "--workers", 2)
    assert proc.returncode == 0, proc.stderr
    got, lines = records(out)
    assert lines == len(got) == 8
    sweep_seed = load_scenario(PAPER_4).seed  # the default sweep seed
    for r in got.values():
        assert r["run_id"] == run_id(r["params"], r["replicate"])
        assert r["seed"] == derive_seed(sweep_seed, r["run_id"])
        assert r["status"] == "ok" and r["summary"]["algorithm"] == r["params"]["algorithm"]
    assert len({r["seed"] for r in got.values()}) == 8
    csv_rows = (out / "results.csv").read_text().splitlines()
    assert len(csv_rows) == 9 and csv_rows[0].startswith("run_id,replicate,seed,status")
    summary = (out / "summary.csv").read_text().splitlines()
    assert len(summary) == 1 + 4  # one row per combination, seeds aggregated
    assert "travel_time_s_ci95" in summary[0]
    # ids are stable: the same sweep elsewhere gives the same ids and seeds
    again = load_sweep(str(path))
    assert {r.run_id: r.seed for r in again.runs} == {k: r["seed"] for k, r in got.items()}


def test_a_rerun_skips_finished_runs(tmp_path):
    path = sweep_file(tmp_path, REDUCED.replace("seeds: 2", "seeds: 1"))
    out = tmp_path / "out"
    assert cli("sweep", path, "--out", out, "--workers", 1).returncode == 0
    before = (out / "results.jsonl").read_bytes()
    proc = cli("sweep", path, "--out", out, "--workers", 1)
    assert proc.returncode == 0
    assert "4 already in" in proc.stderr and "running 0" in proc.stderr
    assert (out / "results.jsonl").read_bytes() == before
    # the sweep records its provenance once, and each resumption beside it
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["provenance"]["manet_sim"] and len(manifest["resumed"]) == 1
    first = json.loads((out / "results.jsonl").read_text().splitlines()[0])
    assert "provenance" not in first["summary"]


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL])
def test_an_interrupted_sweep_keeps_whole_lines_and_resumes_to_the_same_results(tmp_path, how):
    # 60 runs: enough left after the third that the signal lands mid-sweep
    # even on a loaded machine (one run takes about 0.2 s)
    total = 60
    text = REDUCED.replace("seeds: 2", f"seeds: {total // 2}").replace(
        "[direct, collision-only]", "[collision-only]")
    path = sweep_file(tmp_path, text)
    out, ref = tmp_path / "out", tmp_path / "ref"
    # Ctrl-C's default action in the sweep, even when the tests run as a
    # background job, whose children inherit SIGINT ignored
    proc = subprocess.Popen([sys.executable, "-m", "manet_sim", "sweep", str(path),
                             "--out", str(out), "--workers", "2"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        jsonl = out / "results.jsonl"
        if jsonl.exists() and jsonl.read_text().count("\n") >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(how)
    _, err = proc.communicate(timeout=60)
    if how == signal.SIGINT:
        assert proc.returncode == 130 and "run the same command again" in err
        assert "Traceback" not in err
    raw = (out / "results.jsonl").read_text()
    assert raw.endswith("\n")
    kept = [json.loads(line) for line in raw.splitlines()]  # every line is whole
    assert 3 <= len(kept) < total
    proc = cli("sweep", path, "--out", out, "--workers", 2)
    assert proc.returncode == 0, proc.stderr
    assert f"{len(kept)} already in" in proc.stderr
    got, lines = records(out)
    assert lines == len(got) == total  # every run exactly once
    assert cli("sweep", path, "--out", ref, "--workers", 2).returncode == 0
    want, _ = records(ref)
    assert {k: without_timing(r["summary"]) for k, r in got.items()} == \
           {k: without_timing(r["summary"]) for k, r in want.items()}
    csv_rows = (out / "results.csv").read_text().splitlines()
    assert len(csv_rows) == total + 1


def test_a_bad_override_is_refused_before_anything_runs(tmp_path):
    path = sweep_file(tmp_path, REDUCED.replace("time.Ts: [0.5, 1.0]", "time.Ts: [0.5, -1]")
                      .replace("algorithm:", "time.Tss: [1]\n  algorithm:"))
    out = tmp_path / "out"
    proc = cli("sweep", path, "--out", out)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines[0].startswith(f"{path}:4:") and "grid.time.Ts[1]" in lines[0]
    assert "positive" in lines[0]
    assert any("grid.time.Tss" in line and "unknown key" in line for line in lines)
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_an_override_through_a_value_names_the_key(tmp_path):
    path = sweep_file(tmp_path, "base: paper-4-robots.yaml\ngrid:\n  time.Ts.x: [1]\n")
    with pytest.raises(ScenarioError) as err:
        load_sweep(str(path))
    assert "grid.time.Ts.x[0]" in str(err.value) and "cannot override" in str(err.value)


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    path = sweep_file(tmp_path, REDUCED.replace("seeds: 2", "seeds: 1"))
    out = tmp_path / "out"
    assert cli("sweep", path, "--out", out, "--workers", 1).returncode == 0
    other = sweep_file(tmp_path, REDUCED.replace("seeds: 2", "seeds: 1\nseed: 99"), "other.yaml")
    proc = cli("sweep", other, "--out", out)
    assert proc.returncode == 2 and "another sweep" in proc.stderr
    assert len((out / "results.jsonl").read_text().splitlines()) == 4


def thread_pool():
    return sw.Pool(cf.ThreadPoolExecutor(2), "2 threads")


def test_a_run_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    import manet_sim.pipeline as pipeline
    spec = load_sweep(str(sweep_file(tmp_path, REDUCED)))
    doomed = spec.runs[3]
    real = pipeline.simulate

    def simulate(scenario):
        if scenario.seed == doomed.seed:
            raise RuntimeError("boom")
        return real(scenario)
    monkeypatch.setattr(pipeline, "simulate", simulate)
    results = sw.Results(tmp_path / "out", spec)
    results.open()
    assert sw.execute(list(spec.runs), thread_pool(), results) == 8
    got, lines = records(tmp_path / "out")
    assert lines == 8 and got[doomed.run_id]["status"] == "error"
    assert got[doomed.run_id]["error"] == "RuntimeError: boom"
    assert sum(r["status"] == "ok" for r in got.values()) == 7
    rows = sw.aggregate(list(got.values()), list(spec.keys))
    assert sum(r["errors"] for r in rows) == 1


def test_run_task_records_a_failing_simulation_instead_of_raising():
    outcome = sw.run_task("<test>", {"name": "x"})  # no robots, no leader
    assert outcome["status"] == "error" and "robots" in outcome["error"]


def test_a_broken_executor_stops_the_sweep_without_recording_its_runs(tmp_path):
    spec = load_sweep(str(sweep_file(tmp_path, REDUCED)))
    results = sw.Results(tmp_path / "out", spec)
    results.open()

    def task(source, data):
        raise OSError("worker lost")  # stands for the executor failing the future
    with pytest.raises(sw.ExecutorBroke):
        sw.execute(list(spec.runs), thread_pool(), results, task=task)
    assert not (tmp_path / "out" / "results.jsonl").exists()


def test_a_torn_last_line_is_dropped_on_resume(tmp_path):
    spec = load_sweep(str(sweep_file(tmp_path, REDUCED)))
    out = tmp_path / "out"
    results = sw.Results(out, spec)
    results.open()
    whole = {"run_id": spec.runs[0].run_id, "params": spec.runs[0].params, "summary": None,
             "status": "error", "error": "x"}
    results.append(whole)
    with open(out / "results.jsonl", "a") as fh:
        fh.write('{"run_id": "torn", "par')
    again = sw.Results(out, spec)
    again.open()
    assert list(again.records) == [spec.runs[0].run_id]
    assert (out / "results.jsonl").read_text().count("\n") == 1
    assert len((out / "results.csv").read_text().splitlines()) == 2


def test_stats_give_the_t_interval():
    st = sw.stats([1.0, 2.0, 3.0])
    assert st["n"] == 3 and st["mean"] == 2.0 and st["std"] == 1.0
    assert st["ci95"] == pytest.approx(4.302653 / np.sqrt(3), rel=1e-6)
    assert sw.stats([5.0])["ci95"] is None and sw.stats([])["mean"] is None


def test_plot_draws_one_figure_per_swept_parameter(tmp_path):
    path = sweep_file(tmp_path, REDUCED.replace("seeds: 2", "seeds: 1"))
    out = tmp_path / "out"
    assert cli("sweep", path, "--out", out, "--workers", 1).returncode == 0
    proc = cli("plot", out)
    assert proc.returncode == 0, proc.stderr
    figure = out / "plots" / "time.Ts.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 10_000
    assert not (out / "plots" / "robot_defaults.comm_range.png").exists()  # one value only


def test_dask_local_cluster_gives_the_local_executor_results(tmp_path):
    pytest.importorskip("distributed")
    path = sweep_file(tmp_path, REDUCED)
    a, b = tmp_path / "local", tmp_path / "dask"
    assert cli("sweep", path, "--out", a, "--workers", 2).returncode == 0
    proc = cli("sweep", path, "--out", b, "--workers", 2, "--scheduler", "local")
    assert proc.returncode == 0, proc.stderr
    assert "Dask LocalCluster" in proc.stderr
    got, _ = records(b)
    want, _ = records(a)
    assert got.keys() == want.keys()
    for k in want:
        assert got[k]["seed"] == want[k]["seed"]
        assert without_timing(got[k]["summary"]) == without_timing(want[k]["summary"])


# --- generated team layouts ------------------------------------------------------


BASE = """\
name: gen
leader: 1
robots: {generate: FAMILY, count: COUNT, spacing: 1.4}
"""


@pytest.mark.parametrize("family", ["crossing-columns", "circle-swap", "grid-shift",
                                    "grid-flip", "head-on", "random-swap"])
@pytest.mark.parametrize("count", [1, 4, 7, 32])
def test_generated_layouts_have_the_count_apart_and_connected(family, count, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(BASE.replace("FAMILY", family).replace("COUNT", str(count)))
    scenario = load_scenario(path)
    assert [r.id for r in scenario.robots] == list(range(1, count + 1))
    starts = np.array([r.start for r in scenario.robots])
    goals = np.array([r.goal for r in scenario.robots])
    for ps in (starts, goals):
        d = np.linalg.norm(ps[:, None] - ps[None], axis=2) + np.eye(count) * 1e9
        assert d.min() >= 1.4 - 1e-6 or count == 1
    d = np.linalg.norm(starts[:, None] - starts[None], axis=2)
    g = nx.from_numpy_array((d < 3.0).astype(int))
    assert nx.is_connected(g)
    assert not np.allclose(starts, goals)


def test_crossing_columns_follow_the_paper_16_pattern():
    scenario = load_scenario(ROOT / "scenarios" / "team-size-base.yaml")
    ys = [r.start[1] for r in scenario.robots]
    goals = [r.goal[1] for r in scenario.robots]
    assert goals[:4] == [ys[2], ys[3], ys[0], ys[1]]


@pytest.mark.parametrize("bad, key, words", [
    ("{generate: spiral, count: 4}", "robots.generate", "crossing-columns"),
    ("{generate: grid-shift, count: 1000000}", "robots.count", "1 to 10000"),
    ("{generate: grid-shift, count: 4, spacing: -1}", "robots.spacing", "positive"),
    ("{generate: grid-shift}", "robots.count", "missing"),
    ("{generate: grid-shift, count: 4, sides: 3}", "robots.sides", "unknown key"),
])
def test_a_bad_layout_is_refused_with_its_key(bad, key, words, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: gen
        leader: 1
        robots: {bad}
        """))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert any(p.key == key and words in p.message and p.line == 3
               for p in err.value.problems), str(err.value)


def test_team_size_is_sweepable(tmp_path):
    spec = load_sweep(str(ROOT / "scenarios" / "sweeps" / "team-size.yaml"))
    counts = sorted({r.params["robots.count"] for r in spec.runs})
    assert counts == [4, 8, 16, 32, 64, 128, 256]
    big = next(r for r in spec.runs if r.params["robots.count"] == 256)
    from manet_sim.scenario import build_scenario
    from manet_sim.scenario.yaml_source import Document
    assert len(build_scenario(Document(*big.task())).robots) == 256


# --- shares get the Wilson interval; every record names the command that repeats it --------


def test_the_wilson_interval_of_2_of_3_is_inside_0_1():
    low, high = sw.wilson(2, 3)
    assert (round(low, 4), round(high, 4)) == (0.2077, 0.9385)
    st = sw.share_stats([1.0, 1.0, 0.0])
    assert st["mean"] == pytest.approx(2 / 3)
    assert (st["low"], st["high"]) == (low, high)
    assert st["ci95"] == pytest.approx((high - low) / 2)


def test_the_wilson_interval_of_none_and_all_stays_within_0_1():
    z2 = sw.Z95 ** 2
    assert sw.wilson(0, 5) == (0.0, pytest.approx(z2 / (5 + z2)))  # 0.4345
    assert sw.wilson(5, 5) == (pytest.approx(5 / (5 + z2)), 1.0)  # 0.5655
    for k in range(6):
        low, high = sw.wilson(k, 5)
        assert 0.0 <= low <= k / 5 <= high <= 1.0
    assert sw.share_stats([])["low"] is None


def share_records(feasible):
    return [{"run_id": str(i), "status": "ok", "params": {"time.Ts": 0.5},
             "summary": {"feasible": f, "collisions": int(not f), "travel_time_s": 5.0 + i}}
            for i, f in enumerate(feasible)]


def test_the_table_and_summary_csv_show_shares_with_their_wilson_bounds():
    rows = sw.aggregate(share_records([True, True, False]), ["time.Ts"])
    table = sw.summary_table(rows, ["time.Ts"])
    assert "143" not in table
    assert "67 % [21, 94]" in table and "33 % [6, 79]" in table
    assert "6.00 ± " in table  # continuous metrics keep mean ± t-interval
    head, line = sw.summary_csv(rows, ["time.Ts"]).splitlines()
    cells = dict(zip(head.split(","), line.split(",")))
    assert list(cells)[-4:] == ["feasible_low", "feasible_high", "collisions_low",
                                "collisions_high"]
    assert float(cells["feasible_low"]) == pytest.approx(0.2077, abs=1e-4)
    assert float(cells["feasible_high"]) == pytest.approx(0.9385, abs=1e-4)
    assert float(cells["feasible_ci95"]) == pytest.approx((0.9385 - 0.2077) / 2, abs=1e-4)
    assert float(cells["travel_time_s_ci95"]) == pytest.approx(4.302653 / np.sqrt(3), rel=1e-6)


def test_sweep_figures_draw_shares_of_none_and_all(tmp_path):
    from manet_sim.plots import sweep_figures
    records = share_records([True, True, True])
    records += [{**r, "params": {"time.Ts": 1.0}} for r in share_records([False, False])]
    written = sweep_figures(records, ["time.Ts"], tmp_path)
    assert [p.name for p in written] == ["time.Ts.png"] and written[0].stat().st_size > 10_000


ODD = """\
base: paper-4-robots.yaml
seeds: 1
grid:
  algorithm: [direct]
  time.t_max: [4.0]
  robots.0.goal: [[8.0, 2.5]]
  radio.delay: [{model: uniform, low: 0.001, high: 0.02}]
  name: ["it's a test"]
"""


def test_a_records_command_repeats_its_run(tmp_path, capsys):
    import shlex

    from manet_sim.cli import main
    spec = load_sweep(str(sweep_file(tmp_path, ODD)))
    run = spec.runs[0]
    record = sw.record_of(run, sw.run_task(*run.task()))
    assert record["status"] == "ok", record["error"]
    words = shlex.split(record["command"])
    assert words[:3] == ["manet-sim", "run", str(tmp_path / "paper-4-robots.yaml")]
    assert words[-2:] == ["--seed", str(run.seed)]
    assert "name=it's a test" in words and "algorithm=direct" in words
    out = tmp_path / "again"
    assert main(words[1:] + ["--out", str(out), "--no-plots", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["fingerprint"] == record["summary"]["fingerprint"]
    assert summary["t_end"] <= 4.0 and summary["scenario"] == "it's a test"
