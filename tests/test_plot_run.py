"""`manet-sim plot RUN_DIR`: a run's figures redrawn from its files."""

import numpy as np
import pytest
from pathlib import Path

import manet_sim
from manet_sim.cli import main
from manet_sim.plots import FIGURES
from manet_sim.run_folder import RunFolderError, acting_leaders, read_trace

ROOT = Path(__file__).resolve().parents[1]

PAIR = ROOT / "tests" / "golden" / "planner-pair.yaml"
LEADER_FAILURE = ROOT / "tests" / "golden" / "leader-failure.yaml"


def run_folder(tmp_path, scenario, capsys):
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--no-plots", "--out", str(out)]) == 0
    capsys.readouterr()
    assert (out / "scenario.yaml").exists()  # written by write_run
    return out


def test_plot_draws_a_runs_four_figures_from_its_files(tmp_path, capsys):
    out = run_folder(tmp_path, PAIR, capsys)
    assert not any((out / name).exists() for name in FIGURES)
    assert main(["plot", str(out)]) == 0
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, name
    assert not (out / "mission.gif").exists()


@pytest.mark.parametrize("scenario", [PAIR, LEADER_FAILURE])
def test_the_trace_read_back_is_the_simulated_one(scenario, tmp_path, capsys):
    out = run_folder(tmp_path, scenario, capsys)
    sim = manet_sim.simulate(manet_sim.load_scenario(scenario)).trace
    got = read_trace(out)
    assert got.ids == sim.ids
    assert np.abs(got.t - sim.t).max() <= 1e-6
    for name in ("pos", "vel", "acc"):
        assert np.abs(getattr(got, name) - getattr(sim, name)).max() <= 1e-6, name
    for name in ("layer", "access", "alive", "update", "leader"):
        assert np.array_equal(getattr(got, name), getattr(sim, name)), name
    for name in ("goal", "radius", "comm_range", "max_speed", "max_accel"):
        assert np.array_equal(getattr(got, name), getattr(sim, name)), name
    assert (got.goal_tolerance, got.t_max) == (sim.goal_tolerance, sim.t_max)


def test_string_ids_with_commas_survive_the_round_trip(tmp_path, write, capsys):
    path = write("name: odd\nleader: 'a,1'\nalgorithm: direct\ntime: {t_max: 3}\nrobots:\n"
                 "  - {id: 'a,1', start: [0, 0], goal: [2, 0]}\n"
                 "  - {id: 'b \"2\"', start: [0, 1], goal: [2, 1]}\n")
    out = run_folder(tmp_path, path, capsys)
    got = read_trace(out)
    assert got.ids == ("a,1", 'b "2"')
    assert got.access[-1].tolist() == [-1, 0] and got.leader.tolist() == [0] * len(got.t)


def test_a_folder_that_is_neither_a_run_nor_a_sweep_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("x")
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "trajectories.csv" in err and "results.jsonl" in err


def test_a_run_folder_without_its_scenario_is_one_line_exit_2(tmp_path, capsys):
    out = run_folder(tmp_path, PAIR, capsys)
    (out / "scenario.yaml").unlink()
    assert main(["plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "no scenario.yaml" in err
    with pytest.raises(RunFolderError):
        read_trace(out)


def test_acting_leaders_follow_layer_0():
    layer = np.array([[0, 1, 2], [4, 0, 1], [0, 0, 1], [0, 1, 2], [4, 4, 4]])
    alive = np.array([[1, 1, 1], [0, 1, 1], [1, 1, 1], [1, 1, 1], [1, 1, 1]], bool)
    update = np.array([[1, 1, 1], [1, 5, 5], [3, 6, 6], [7, 7, 7], [7, 7, 7]])
    # the newest update leads; nobody at layer 0 keeps the previous leader
    assert acting_leaders(layer, alive, update, 0).tolist() == [0, 1, 1, 0, 0]
    update[2] = [6, 6, 6]  # a tie goes to the designated leader's side of the order
    assert acting_leaders(layer, alive, update, 0).tolist() == [0, 1, 0, 0, 0]
