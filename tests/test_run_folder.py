"""A run folder a colleague can reuse: readable files, CSV that survives any
robot id, provenance in summary.json, and a scenario.yaml that repeats the run."""

import csv
import io
import json
import os
import re
import shutil
import stat
import subprocess
import textwrap
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from manet_sim import provenance, report
from manet_sim.cli import main
from manet_sim.pipeline import simulate
from manet_sim.scenario import load_scenario
from manet_sim.scenario.dump import to_data, to_yaml
from manet_sim.scenario.model import Robot, RobotParams
from manet_sim.trace import Trace

ROOT = Path(__file__).resolve().parents[1]
SMALL = (ROOT / "tests" / "data" / "small.yaml").read_text(encoding="utf-8")

GOLDEN = ROOT / "tests" / "golden"
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted(GOLDEN.glob("*.yaml"))

ODD_IDS = ("alpha, base", 'say "hi"', "Zoë")
ODD = textwrap.dedent("""\
    name: odd-ids
    algorithm: direct
    leader: "alpha, base"
    time: {t_max: 2.0}
    robots:
      - {id: "alpha, base", start: [0.0, 0.0], goal: [1.0, 0.0]}
      - {id: 'say "hi"', start: [0.0, 1.0], goal: [1.0, 1.0]}
      - {id: Zoë, start: [0.0, 2.0], goal: [1.0, 2.0]}
    """)


@pytest.fixture
def small_result(write):
    return simulate(load_scenario(write(SMALL)))


@pytest.fixture
def odd_folder(write, tmp_path):
    out = tmp_path / "odd"
    report.write_run(simulate(load_scenario(write(ODD))), out)
    return out


# --- permissions -------------------------------------------------------------


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)],
                         ids=["umask-022", "umask-027"])
def test_run_files_get_the_mode_the_umask_gives(small_result, tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        written = report.write_run(small_result, tmp_path / "run")
    finally:
        os.umask(old)
    assert {p.name for p in written} >= {"trajectories.csv", "messages.csv", "scenario.yaml",
                                         "summary.json"}
    assert {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in written} == {
        p.name: oct(mode) for p in written}
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == sorted(p.name for p in written)


def test_atomic_write_replaces_a_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "a.txt"
    report.atomic_write(target, "one\n")
    report.atomic_write(target, "two\n")
    assert target.read_text() == "two\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_summary_is_the_last_file_written_and_scenario_comes_before_it(small_result, tmp_path,
                                                                        monkeypatch):
    order = []
    monkeypatch.setattr(report, "atomic_write", lambda path, text: order.append(path.name))
    report.write_run(small_result, tmp_path / "run")
    assert order[-2:] == ["scenario.yaml", "summary.json"]


# --- CSV ---------------------------------------------------------------------


def read_rows(path):
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.reader(fh))


def test_robot_ids_with_commas_quotes_and_accents_round_trip_through_csv(odd_folder):
    rows = read_rows(odd_folder / "trajectories.csv")
    header, body = rows[0], rows[1:]
    assert tuple(header) == report.TRAJECTORY_COLUMNS
    assert body and all(len(r) == len(header) for r in body)
    robot, access = header.index("robot"), header.index("access")
    assert {r[robot] for r in body} == set(ODD_IDS)
    assert [r[robot] for r in body[:3]] == list(ODD_IDS)
    assert {r[access] for r in body} <= set(ODD_IDS) | {""}
    assert {r[access] for r in body} & set(ODD_IDS)  # some robot did pick an access robot

    rows = read_rows(odd_folder / "messages.csv")
    header, body = rows[0], rows[1:]
    assert tuple(header) == report.MESSAGE_COLUMNS
    assert body and all(len(r) == len(header) for r in body)
    assert {r[header.index("src")] for r in body} == set(ODD_IDS)
    assert {r[header.index("dst")] for r in body} <= set(ODD_IDS) | {""}


def test_robot_ids_with_commas_quotes_and_accents_round_trip_through_pandas(odd_folder):
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(odd_folder / "trajectories.csv", dtype={"robot": str, "access": str})
    assert list(frame.columns) == list(report.TRAJECTORY_COLUMNS)
    assert set(frame["robot"]) == set(ODD_IDS)
    assert frame["x"].dtype == float and frame["robot"].notna().all()
    msgs = pd.read_csv(odd_folder / "messages.csv", dtype={"src": str, "dst": str})
    assert set(msgs["src"]) == set(ODD_IDS)


def tiny_trace(ids):
    """One sample of two robots, by hand: robot 0 leads, robot 1 hangs on it."""
    n = len(ids)
    return Trace(ids=ids, t=np.array([0.25]), pos=np.array([[[1.0, -2.5], [1 / 3, 4.0]]]),
                 vel=np.zeros((1, n, 2)), acc=np.array([[[0.0, 1e-7], [-1.0, 0.5]]]),
                 layer=np.array([[0, -1]]), access=np.array([[-1, 0]]),
                 stamp=np.array([[[0, 3, 0], [-1, -1, -1]]]), alive=np.array([[True, False]]),
                 leader=np.array([0]), goal=np.zeros((n, 2)), radius=np.full(n, 0.15),
                 comm_range=np.full(n, 3.0), max_speed=np.ones(n), max_accel=np.ones(n),
                 goal_tolerance=0.05, t_max=1.0)


def test_csv_rows_keep_their_columns_and_number_formatting():
    trace = tiny_trace((7, 8))
    trace.rounds.record(1, 2, 0.5, 0.5125, "ok", 1, 0, 0.0123456, 17, 1.5e-7, 3, 0,
                        ids=((0,), (), (0, 1), (0,)))
    assert report.trajectories_csv(trace) == (
        "t,robot,x,y,vx,vy,ax,ay,layer,access,update,alive\n"
        "0.250000,7,1.000000,-2.500000,0.000000,0.000000,0.000000,0.000000,0,,3,1\n"
        "0.250000,8,0.333333,4.000000,0.000000,0.000000,-1.000000,0.500000,,7,,0\n")
    assert report.rounds_csv(trace) == (
        "robot,round,t_start,t_ready,status,waited,missing,solve_ms,iterations,violation,"
        "avoid,near,overrun,waited_ids,missing_ids,avoided_ids,near_ids\n"
        "8,2,0.500000,0.512500,ok,1,0,12.346,17,1.5e-07,3,0,0,7,,7 8,7\n")


def test_ids_with_line_breaks_round_trip_in_every_csv():
    ids = ("carriage\rreturn", "new\nline")
    trace = tiny_trace(ids)
    trace.rounds.record(0, 0, 0.0, 0.01, "ok", 0, 0, 0.001, 1, 0.0, 0, 0)

    class Ping:
        KIND = "PING"

    trace.messages.record(0.1, 1, Ping(), np.array([0]), 0.002, None)
    for text, column in ((report.trajectories_csv(trace), 1), (report.messages_csv(trace), 4),
                         (report.rounds_csv(trace), 0)):
        rows = list(csv.reader(io.StringIO(text, newline="")))
        assert {len(r) for r in rows} == {len(rows[0])}
        assert {r[column] for r in rows[1:]} <= set(ids)


# --- provenance --------------------------------------------------------------


def test_summary_json_holds_provenance(small_result, tmp_path):
    report.write_run(small_result, tmp_path / "run")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    prov = summary["provenance"]
    assert summary == small_result.summary  # what the CLI prints is what was written
    assert prov["manet_sim"] == "0.1.0" and re.fullmatch(r"\d+\.\d+\.\d+.*", prov["python"])
    assert set(prov["packages"]) == {"numpy", "scipy", "simpy", "networkx", "pyyaml"}
    assert prov["packages"]["numpy"] == np.__version__
    assert set(prov["platform"]) == {"name", "machine"}
    assert isinstance(prov["command"], list)
    for lib in prov["blas"]:  # None only without threadpoolctl
        assert set(lib) == {"internal_api", "version", "architecture", "num_threads", "filepath"}
        assert "/" not in (lib["filepath"] or "")
    assert prov["blas"], "numpy's BLAS should be found"


@pytest.mark.skipif(not (ROOT / ".git").exists() or shutil.which("git") is None,
                    reason="not a git checkout")
def test_provenance_names_the_commit_of_the_checkout():
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    git = provenance.collect()["git"]
    assert git["commit"] == head and isinstance(git["dirty"], bool)


def test_provenance_without_git_says_none(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # no git to be found
    provenance._git_cached.cache_clear()
    try:
        assert provenance.collect()["git"] is None
    finally:
        provenance._git_cached.cache_clear()


def test_provenance_records_the_command_and_blas_environment(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    prov = provenance.collect(["manet-sim", "run", "x.yaml"])
    assert prov["command"] == ["manet-sim", "run", "x.yaml"]
    assert prov["env"]["OPENBLAS_CORETYPE"] == "Haswell" and "OMP_NUM_THREADS" not in prov["env"]


def test_provenance_runs_git_once_per_process(monkeypatch):
    provenance.collect()
    calls = []
    monkeypatch.setattr(provenance.subprocess, "run", lambda *a, **k: calls.append(a))
    first, again = provenance.collect(), provenance.collect()
    assert calls == [] and first == again
    again["packages"]["numpy"] = "changed"  # callers get copies, not the cache
    assert provenance.collect()["packages"]["numpy"] == np.__version__


# --- scenario.yaml -----------------------------------------------------------


def assert_same_scenario(got, want):
    for f in fields(want):
        if f.compare:
            assert getattr(got, f.name) == getattr(want, f.name), f.name


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.name)
def test_resolved_scenario_loads_back_to_the_same_scenario(path, tmp_path):
    scenario = load_scenario(path)
    assert_same_scenario(load_scenario(to_data(scenario)), scenario)
    written = tmp_path / "scenario.yaml"
    written.write_text(to_yaml(scenario), encoding="utf-8")
    assert_same_scenario(load_scenario(written), scenario)


def test_resolved_scenario_fills_in_every_key():
    base = load_scenario(ROOT / "scenarios" / "team-size-base.yaml")  # a generated layout
    data = to_data(base)
    assert isinstance(data["robots"], list) and len(data["robots"]) == len(base.robots) == 16
    robot_keys = [f.name for f in fields(Robot) if f.name != "params"]
    robot_keys += [f.name for f in fields(RobotParams)]
    assert all(list(r) == robot_keys for r in data["robots"])

    def every_key(obj, node, where):
        for f in fields(obj):
            if f.metadata.get("internal") or f.name in ("robots", "events"):
                continue
            assert f.name in node, f"{where}{f.name}"
            value = getattr(obj, f.name)
            if hasattr(value, "__dataclass_fields__"):
                every_key(value, node[f.name], f"{where}{f.name}.")

    every_key(base, data, "")
    assert "source" not in data
    assert data["radio"]["delay"] == {"model": "constant", "value": 0.002}
    assert data["radio"]["jitter"] == {"model": "none"}
    events = to_data(load_scenario(GOLDEN / "leader-failure.yaml"))["events"]
    assert events == [{"t": 1.2, "fail": "a", "mode": "coast"}, {"t": 4.2, "recover": "a"}]


def test_resolved_yaml_keeps_every_float_and_every_id_as_text(tmp_path):
    ids = ["1e5", "007", "yes", "null", "~", "Zoë", "a: b", "#x"]
    robots = [{"id": rid, "start": [0.0, 1.5 * k], "goal": [0.1 + 0.2, 1.5 * k + 1 / 3]}
              for k, rid in enumerate(ids)]
    scenario = load_scenario({"name": "odd", "leader": "1e5", "robots": robots,
                              "time": {"t_max": 12.345678901234567, "Tc": 1e-7 * 3e6},
                              "radio": {"delay": {"model": "distance", "base": 1.2345e-05,
                                                  "per_meter": 2 ** -30}}})
    path = tmp_path / "scenario.yaml"
    path.write_text(to_yaml(scenario), encoding="utf-8")
    again = load_scenario(path)
    assert again.ids == tuple(ids)
    assert_same_scenario(again, scenario)


def test_running_the_resolved_scenario_repeats_the_run(tmp_path, capsys):
    first, second = tmp_path / "d1", tmp_path / "d2"
    assert main(["run", str(GOLDEN / "radio-faults.yaml"), "--out", str(first),
                 "--no-plots", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert main(["run", str(first / "scenario.yaml"), "--out", str(second),
                 "--no-plots", "--json"]) == 0
    capsys.readouterr()
    one = json.loads((first / "summary.json").read_text())
    two = json.loads((second / "summary.json").read_text())
    assert printed == one and "provenance" in one
    assert one["fingerprint"] == two["fingerprint"]
    assert (first / "scenario.yaml").read_text() == (second / "scenario.yaml").read_text()
