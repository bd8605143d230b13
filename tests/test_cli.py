"""`manet-sim run` and `validate`: files written, exit statuses, safety of
existing output, determinism of the whole trace."""

import csv
import json
from pathlib import Path

import pytest

from manet_sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"
SMALL = (ROOT / "tests" / "data" / "small.yaml").read_text(encoding="utf-8")

SUMMARY_KEYS = {"scenario", "algorithm", "seed", "feasible", "travel_time_s", "comm_failure_pct",
                "routing_failure_pct", "min_distance_m", "collisions", "messages_sent",
                "messages_delivered", "solver", "robots"}
OUTPUTS = ("summary.json", "trajectories.csv", "messages.csv")


def run(args, capsys):
    if args[0] == "run" and "--plots" not in args:
        args = args + ["--no-plots"]
    args = [a for a in args if a != "--plots"]
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_writes_the_trace_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    code, stdout, _ = run(["run", str(PAPER_4), "--algorithm", "direct", "--out", str(out)], capsys)
    assert code == 0 and "travel time" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["algorithm"] == "direct" and summary["scenario"] == "paper-4-robots"
    assert set(summary["solver"]) >= {"solves", "median_ms", "p90_ms", "failures"}
    assert [r["id"] for r in summary["robots"]] == [1, 2, 3, 4]
    # direct ignores the others: robots 1 and 2 collide where they cross
    assert summary["collisions"] == 1 and summary["feasible"] is False
    assert summary["travel_time_s"] == pytest.approx(8.2462 + 1.0 - (2 * 0.05) ** 0.5, abs=2e-3)

    rows = list(csv.DictReader((out / "trajectories.csv").open()))
    assert list(rows[0])[:10] == ["t", "robot", "x", "y", "vx", "vy", "ax", "ay", "layer", "access"]
    assert {r["layer"] for r in rows if r["robot"] == "1"} == {"0"}  # the leader
    assert {r["access"] for r in rows if r["t"] == "0.000000"} == {"", "1", "2"}
    times = sorted({float(r["t"]) for r in rows})
    assert len(rows) == 4 * len(times)
    assert max(b - a for a, b in zip(times, times[1:])) <= 0.05 + 1e-9
    msgs = list(csv.DictReader((out / "messages.csv").open()))
    assert {"t_send", "t_deliver", "kind", "src", "dst"} <= set(msgs[0])
    delivered = [m for m in msgs if m["status"] == "delivered"]
    assert len(delivered) == summary["messages_delivered"] > 0
    assert all(float(m["t_deliver"]) - float(m["t_send"]) == pytest.approx(0.002) for m in delivered)


def test_json_prints_the_summary_alone(tmp_path, capsys):
    code, stdout, _ = run(["run", str(PAPER_4), "--algorithm", "direct", "--seed", "5",
                           "--out", str(tmp_path / "o"), "--json"], capsys)
    assert code == 0
    summary = json.loads(stdout)
    assert summary["seed"] == 5 and SUMMARY_KEYS <= set(summary)
    assert summary == json.loads((tmp_path / "o" / "summary.json").read_text())


def test_existing_results_are_never_overwritten_without_force(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("precious")
    code, _, err = run(["run", str(PAPER_4), "--algorithm", "direct", "--out", str(out)], capsys)
    assert code == 2 and "--force" in err and len(err.strip().splitlines()) == 1
    assert (out / "summary.json").read_text() == "precious"
    code, _, _ = run(["run", str(PAPER_4), "--algorithm", "direct", "--out", str(out), "--force"], capsys)
    assert code == 0 and json.loads((out / "summary.json").read_text())["algorithm"] == "direct"


def test_out_that_is_a_file_or_unwritable_is_one_clear_line(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = run(["run", str(PAPER_4), "--algorithm", "direct", "--out", str(f)], capsys)
    assert code == 2 and "not a folder" in err and f.read_text() == "x"
    code, _, err = run(["run", str(PAPER_4), "--algorithm", "direct", "--out", str(f / "sub")], capsys)
    assert code == 2 and "cannot create folder" in err


def test_default_output_folder_is_new_under_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for expected in ("paper-4-robots-direct-seed1", "paper-4-robots-direct-seed1-2"):
        code, stdout, _ = run(["run", str(PAPER_4), "--algorithm", "direct"], capsys)
        assert code == 0 and (tmp_path / "runs" / expected / "summary.json").is_file()


def test_planning_runs_write_their_rounds(tmp_path, capsys):
    code, stdout, _ = run(["run", str(PAPER_4), "--out", str(tmp_path / "o")], capsys)
    assert code == 0 and "solver" in stdout
    rounds = list(csv.DictReader((tmp_path / "o" / "rounds.csv").open()))
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    # every round is a row; a robot resting at its goal solves nothing
    solved = [r for r in rounds if r["status"] != "rest"]
    assert summary["algorithm"] == "adaptive" and len(solved) == summary["solver"]["solves"]
    assert len(rounds) > len(solved)  # robots that arrived rest before the run ends
    assert {"robot", "round", "status", "solve_ms", "iterations", "violation"} <= set(rounds[0])


def test_bad_usage_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", str(PAPER_4), "--seed", "-3"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["run", str(PAPER_4), "--algorithm", "teleport"])
    assert info.value.code == 2


def test_validate(capsys):
    code, stdout, _ = run(["validate", str(PAPER_4)], capsys)
    assert code == 0 and "ok (4 robots" in stdout


def test_same_seed_same_bytes_other_seed_other_messages(tmp_path, write, capsys):
    path = write(SMALL)  # uniform delays and 10 % loss
    dirs = {}
    for label, seed in (("a", "3"), ("b", "3"), ("c", "4")):
        dirs[label] = tmp_path / label
        assert run(["run", str(path), "--seed", seed, "--out", str(dirs[label])], capsys)[0] == 0
    for name in OUTPUTS:
        assert (dirs["a"] / name).read_bytes() == (dirs["b"] / name).read_bytes(), name
    assert (dirs["a"] / "messages.csv").read_bytes() != (dirs["c"] / "messages.csv").read_bytes()
    statuses = {row["status"] for row in csv.DictReader((dirs["a"] / "messages.csv").open())}
    assert {"delivered", "lost"} <= statuses


def test_run_draws_its_figures(tmp_path, capsys):
    out = tmp_path / "o"
    code, _, _ = run(["run", str(PAPER_4), "--algorithm", "collision-only", "--out", str(out),
                      "--plots"], capsys)
    assert code == 0
    for name in ("trajectories.png", "layers.png", "distances.png", "connectivity.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, name


def test_compare_prints_one_row_per_algorithm_and_json(tmp_path, capsys):
    code, stdout, _ = run(["compare", str(PAPER_4), "--algorithms", "direct,collision-only"], capsys)
    lines = stdout.strip().splitlines()
    assert code == 0 and lines[1].split()[:3] == ["algorithm", "feasible", "travel"]
    assert [ln.split()[0] for ln in lines[3:]] == ["direct", "collision-only"]
    code, stdout, _ = run(["compare", str(PAPER_4), "--algorithms", "direct,adaptive", "--json",
                           "--out", str(tmp_path / "c"), "--no-plots"], capsys)
    doc = json.loads(stdout)
    assert code == 0 and doc["scenario"] == "paper-4-robots" and doc["seed"] == 1
    assert [r["algorithm"] for r in doc["runs"]] == ["direct", "adaptive"]
    assert all(SUMMARY_KEYS <= set(r) for r in doc["runs"])
    assert (tmp_path / "c" / "adaptive" / "rounds.csv").is_file()
    assert json.loads((tmp_path / "c" / "direct" / "summary.json").read_text()) == doc["runs"][0]
    assert main(["compare", str(PAPER_4), "--algorithms", "adaptive,warp"]) == 2
    assert "warp" in capsys.readouterr().err
    code, stdout, _ = run(["compare", str(PAPER_4), "--algorithms", "direct", "collision-only",
                           "--json"], capsys)
    assert code == 0
    assert [r["algorithm"] for r in json.loads(stdout)["runs"]] == ["direct", "collision-only"]


def test_the_mission_animation_is_a_gif_with_frames(tmp_path):
    from PIL import Image

    import manet_sim
    from manet_sim.plots import animate

    result = manet_sim.simulate(manet_sim.load_scenario(PAPER_4))
    path = animate(result.trace, tmp_path / "mission.gif", "t", frames=8)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 8
        first = im.convert("RGB").tobytes()
        im.seek(7)
        assert im.convert("RGB").tobytes() != first  # the robots moved
