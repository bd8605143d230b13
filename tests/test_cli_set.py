"""`--set KEY=VALUE` on run and compare: overrides by dotted key, values as
YAML, problems reported at the override in one line."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from manet_sim.cli import main
from manet_sim.scenario import ScenarioError
from manet_sim.scenario.overrides import override_text, parse_override

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_set_changes_the_run(tmp_path, capsys):
    out = tmp_path / "o"
    code, stdout, err = run(["run", str(PAPER_4), "--set", "algorithm=direct",
                             "--set", "time.t_max=3", "--set", "robots.0.goal=[8, 2.5]",
                             "--set", "radio.delay={model: uniform, low: 0.001, high: 0.02}",
                             "--out", str(out), "--no-plots", "--json"], capsys)
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["algorithm"] == "direct" and summary["t_end"] == pytest.approx(3.0)
    rows = list(csv.DictReader((out / "trajectories.csv").open()))
    assert max(float(r["t"]) for r in rows) == pytest.approx(3.0)
    delays = [float(m["t_deliver"]) - float(m["t_send"])
              for m in csv.DictReader((out / "messages.csv").open()) if m["t_deliver"]]
    assert 0.001 - 1e-9 <= min(delays) < max(delays) <= 0.02 + 1e-9
    # robot 1 heads for (8, 2.5) now: its heading at the start points there
    first = next(r for r in rows if r["robot"] == "1" and float(r["t"]) > 0.5)
    assert float(first["vy"]) / float(first["vx"]) == pytest.approx(2.5 / 8, rel=1e-3)


def test_a_bad_value_is_one_line_at_the_override_exit_2():
    proc = subprocess.run([sys.executable, "-m", "manet_sim", "run",
                           "scenarios/paper-4-robots.yaml", "--set", "time.Ts=-1"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr == "--set time.Ts=-1: time.Ts: expected a positive number, got -1.0\n"
    assert proc.stdout == ""


@pytest.mark.parametrize("arg, words", [
    ("time.nope=1", ["--set time.nope=1: time.nope: unknown key"]),
    ("robots.9.goal=[1, 2]", ["--set robots.9.goal=[1, 2]: robots[9].goal: cannot override",
                              "list of 4"]),
    ("time.Ts.x=1", ["time.Ts.x: cannot override: time.Ts holds 0.5"]),
    ("radio.delay={model: uniform, low: -1, high: 0.02}", ["radio.delay.low: expected a number"]),
    ("radio.delay={model: uniform", ["radio.delay: cannot read the value: YAML syntax error"]),
    ("novalue", ["--set: novalue: expected KEY=VALUE"]),
    ("time.Ts=", ["time.Ts: expected a YAML value"]),
    ("=1", ["(key): expected a dotted scenario key"]),
    ("seed=4", ["--set seed=4: seed:", "use --seed"]),
    ("planner.follow_share=0.5", ["planner.follow_share: expected a number in [0, 0.5)"]),
])
def test_a_bad_override_exits_2_naming_its_key(arg, words, tmp_path, capsys):
    code, stdout, err = run(["run", str(PAPER_4), "--set", arg, "--out", str(tmp_path / "o")],
                            capsys)
    assert code == 2 and stdout == ""
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err
    assert not (tmp_path / "o").exists()


def test_a_problem_of_the_file_keeps_its_place(write, capsys):
    path = write(PAPER_4.read_text().replace("Tp: 2.0", "Tp: -2.0"))
    code, _, err = run(["run", str(path), "--set", "algorithm=direct"], capsys)
    assert code == 2
    assert err.startswith(f"{path}:10:") and "time.Tp" in err and "--set" not in err
    # a problem the override brings about elsewhere names the override
    code, _, err = run(["run", str(PAPER_4), "--set", "robot_defaults.radius=2"], capsys)
    assert code == 2
    assert err.startswith(f"{PAPER_4}:") and "(with --set robot_defaults.radius=2)" in err


def test_compare_takes_set_and_refuses_algorithm(capsys):
    code, stdout, err = run(["compare", str(PAPER_4), "--algorithms", "direct",
                             "--set", "time.t_max=2", "--json"], capsys)
    assert code == 0, err
    assert json.loads(stdout)["runs"][0]["t_end"] == pytest.approx(2.0)
    code, _, err = run(["compare", str(PAPER_4), "--set", "algorithm=direct"], capsys)
    assert code == 2 and "--algorithms" in err


@pytest.mark.parametrize("value", [0.25, 1e-05, -3, 10**20, True, None, "direct", "yes", "1.5",
                                   "", " padded", "it's", "a=b", [8, 2.5],
                                   {"model": "uniform", "low": 0.001, "high": 0.02}])
def test_override_text_reads_back_as_the_value(value):
    o = parse_override(override_text("some.key", value))
    assert o.key == "some.key" and o.value == value and type(o.value) is type(value)


def test_a_later_override_of_a_key_wins(capsys, tmp_path):
    code, stdout, err = run(["run", str(PAPER_4), "--set", "algorithm=adaptive",
                             "--set", "algorithm=direct", "--set", "time.t_max=1",
                             "--out", str(tmp_path / "o"), "--no-plots", "--json"], capsys)
    assert code == 0, err
    assert json.loads(stdout)["algorithm"] == "direct"


def test_parse_override_raises_scenario_error():
    with pytest.raises(ScenarioError) as err:
        parse_override("novalue")
    assert str(err.value) == "--set: novalue: expected KEY=VALUE, such as time.Ts=0.25"
