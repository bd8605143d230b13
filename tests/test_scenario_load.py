"""The loader: the SPEC example loads unchanged; every bad file is refused
with exit 2 and a message naming the file, the line and the key."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from manet_sim import ScenarioError, load_scenario
from manet_sim.cli import main
from manet_sim.scenario.model import ConstantDelay, UniformDelay

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"
SMALL = (ROOT / "tests" / "data" / "small.yaml").read_text(encoding="utf-8")

HEAD = "name: t\nleader: 1\n"
TWO = ("robots:\n"
       "  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}\n"
       "  - {id: 2, start: [0.0, 2.0], goal: [8.0, 0.0]}\n")

# (description, file text, line expected in the message, key expected)
BAD_FILES = [
    ("syntax error", HEAD + "robots: a: b\n", 3, "(syntax)"),
    ("duplicate key", HEAD + TWO + "seed: 1\nseed: 2\n", 7, "seed"),
    ("unknown key", HEAD + TWO + "time:\n  t_max: 5\n  Tx: 1\n", 8, "time.Tx"),
    ("wrong type", HEAD + TWO + "time:\n  t_max: soon\n", 7, "time.t_max"),
    ("wrong vector length", HEAD + "robots:\n  - {id: 1, start: [0.0, 0.0, 1.0], goal: [8.0, 2.0]}\n",
     4, "robots[0].start"),
    ("negative range", HEAD + TWO + "robot_defaults:\n  comm_range: -3.0\n", 7,
     "robot_defaults.comm_range"),
    ("Tc > Tp", HEAD + TWO + "time:\n  Tc: 3.0\n  Tp: 2.0\n", 7, "time.Tc"),
    ("overlapping starts", HEAD + "robots:\n  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}\n"
     "  - {id: 2, start: [0.1, 0.1], goal: [8.0, 0.0]}\n", 5, "robots[1].start"),
    ("overlapping goals", HEAD + "robots:\n  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}\n"
     "  - {id: 2, start: [0.0, 2.0], goal: [8.0, 2.2]}\n", 5, "robots[1].goal"),
    ("comm range not above the radii sum", HEAD + TWO + "robot_defaults:\n  radius: 0.5\n"
     "  comm_range: 1.0\n", 8, "robot_defaults.comm_range"),
    ("comm range of one robot too small", HEAD + "robots:\n"
     "  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}\n"
     "  - {id: 2, start: [0.0, 2.0], goal: [8.0, 0.0], comm_range: 0.3}\n", 5,
     "robots[1].comm_range"),
    ("missing leader", "name: t\n" + TWO, 1, "leader"),
    ("leader not a robot", "name: t\nleader: 7\n" + TWO, 2, "leader"),
    ("empty robot list", HEAD + "robots: []\n", 3, "robots"),
    ("unknown algorithm", HEAD + TWO + "algorithm: best\n", 6, "algorithm"),
    ("loss above one", HEAD + TWO + "radio:\n  loss: 1.5\n", 7, "radio.loss"),
    ("unknown delay model", HEAD + TWO + "radio:\n  delay: {model: gaussian}\n", 7, "radio.delay.model"),
    ("uniform delay low above high", HEAD + TWO + "radio:\n  delay: {model: uniform, low: 0.2, high: 0.1}\n",
     7, "radio.delay.high"),
    ("duplicate robot id", HEAD + "robots:\n  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}\n"
     "  - {id: 1, start: [0.0, 2.0], goal: [8.0, 0.0]}\n", 5, "robots[1].id"),
    ("not a number: infinity", HEAD + TWO + "time:\n  t_max: .inf\n", 7, "time.t_max"),
    ("boolean for a number", HEAD + TWO + "goal_tolerance: true\n", 6, "goal_tolerance"),
    ("integer expected", HEAD + TWO + "planner:\n  knots: 4.5\n", 7, "planner.knots"),
    ("top level is a list", "- 1\n- 2\n", 1, "(document)"),
    ("empty file", "", 1, "(document)"),
]


@pytest.mark.parametrize("label,text,line,key", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_file_exits_2_naming_line_and_key(label, text, line, key, write, capsys):
    path = write(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert f"{path}:{line}:" in err, err
    assert f": {key}: " in err, err


def test_bad_files_fail_the_same_way_from_the_shell(write):
    """One end-to-end check per kind of failure through the real entry point."""
    for label, text, line, key in (BAD_FILES[0], BAD_FILES[1], BAD_FILES[6]):
        path = write(text, name=f"{len(label)}.yaml")
        proc = subprocess.run([sys.executable, "-m", "manet_sim", "run", str(path)],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        assert f"{path}:{line}:" in proc.stderr and key in proc.stderr
        assert proc.stdout == ""


def test_all_errors_of_a_file_are_reported_at_once(write):
    text = HEAD + TWO + "seed: 1\nseed: 2\ntime:\n  t_max: -1\n  Tq: 3\n"
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(text))
    keys = [p.key for p in info.value.problems]
    assert keys == ["seed", "time.t_max", "time.Tq"]
    assert [p.line for p in info.value.problems] == [7, 9, 10]


SPEC_EXAMPLE = """\
name: paper-4-robots
description: Scenario 1 of the paper; robots 1 and 2 cross.
seed: 1
algorithm: adaptive          # direct | collision-only | fixed-topology | adaptive
leader: 1
time:
  t_max: 30.0                # s, the mission is cut off here
  Ts: 0.5                    # routing update period
  Tc: 0.5                    # planning update period
  Tp: 2.0                    # planning horizon
robot_defaults:
  radius: 0.15
  comm_range: 3.0
  sensor_range: 1.5
  max_speed: 1.0
  max_accel: 1.0
robots:
  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}
  - {id: 2, start: [0.0, 2.0], goal: [8.0, 0.0]}
  - {id: 3, start: [0.0, 4.8], goal: [8.0, 4.7]}
  - {id: 4, start: [0.0, -2.9], goal: [8.0, -2.8]}
radio:
  delay: {model: constant, value: 0.002}   # or {model: uniform, low:, high:}
  loss: 0.0                                # per-receiver drop probability
planner:
  knots: 4
  compute_time: 0.0
goal_tolerance: 0.05
"""


def test_the_spec_example_loads_unchanged(write):
    """SPEC §5's example, verbatim."""
    s = load_scenario(write(SPEC_EXAMPLE))
    assert s.name == "paper-4-robots" and s.algorithm == "adaptive" and s.seed == 1
    assert s.ids == (1, 2, 3, 4) and s.leader == 1 and s.leader_index == 0
    assert s.robots[3].start == (0.0, -2.9) and s.robots[3].goal == (8.0, -2.8)
    assert (s.time.t_max, s.time.Ts, s.time.Tc, s.time.Tp) == (30.0, 0.5, 0.5, 2.0)
    p = s.robots[0].params
    assert (p.radius, p.comm_range, p.sensor_range, p.max_speed, p.max_accel) == (0.15, 3.0, 1.5, 1.0, 1.0)
    assert s.radio.delay == ConstantDelay(0.002) and s.radio.loss == 0.0
    assert s.planner.knots == 4 and s.planner.compute_time == 0.0 and s.goal_tolerance == 0.05


def test_the_shipped_scenario_1_is_the_spec_example_on_the_default_profile():
    shipped, spec = load_scenario(PAPER_4), load_scenario(SPEC_EXAMPLE_DICT())
    assert shipped.robots == spec.robots and shipped.time == spec.time
    assert shipped.planner.profile == "safe" and spec.planner.profile == "safe"


def SPEC_EXAMPLE_DICT():
    import yaml
    return yaml.safe_load(SPEC_EXAMPLE)


def test_robot_entries_override_defaults_and_yaml12_floats_read(write):
    s = load_scenario(write(SMALL.replace("{id: b, start: [0.0, 1.0], goal: [4.0, 1.0]}",
                                          "{id: b, start: [0.0, 1.0], goal: [4.0, 1.0], "
                                          "radius: 0.2, max_speed: 5e-1}")))
    assert s.robots[1].params.radius == 0.2 and s.robots[1].params.max_speed == 0.5
    assert s.robots[0].params.radius == 0.15 and s.robots[0].params.max_speed == 1.0
    assert s.radio.delay == UniformDelay(0.001, 0.01)


def test_a_dict_loads_like_a_file_and_reports_keys():
    s = load_scenario({"name": "d", "leader": 0, "robots": [
        {"id": 0, "start": [0, 0], "goal": [1, 0]}]})
    assert s.ids == (0,) and s.robots[0].start == (0.0, 0.0)
    with pytest.raises(ScenarioError, match=r"<dict>: robots\[0\]\.goal: expected 2 numbers"):
        load_scenario({"name": "d", "leader": 0, "robots": [{"id": 0, "start": [0, 0], "goal": [1]}]})


def test_scenarios_are_frozen():
    s = load_scenario(PAPER_4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.seed = 2  # type: ignore[misc]


def test_non_utf8_and_missing_and_folder_inputs_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "bytes.yaml"
    bad.write_bytes(b"name: t\nleader: \xff\n")
    for target, text in ((bad, ":2:9: (file): not UTF-8"), (tmp_path / "nope.yaml", "no such file"),
                         (tmp_path, "is a folder")):
        assert main(["validate", str(target)]) == 2
        err = capsys.readouterr().err
        assert text in err and len(err.strip().splitlines()) == 1, err


def test_recursive_alias_and_huge_team_are_refused(write):
    with pytest.raises(ScenarioError, match="recursive alias"):
        load_scenario(write("name: &a [*a]\n"))
    robots = "".join(f"  - {{id: {i}, start: [{i}.0, 0.0], goal: [{i}.0, 5.0]}}\n" for i in range(10_001))
    with pytest.raises(ScenarioError, match="at most 10000 robots"):
        load_scenario(write("name: t\nleader: 0\nrobots:\n" + robots))


leaf = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True),
                 st.text(max_size=8))
junk = st.recursive(leaf, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                  st.dictionaries(st.text(max_size=6), inner, max_size=4)),
                    max_leaves=12)
PATHS = [("name",), ("leader",), ("seed",), ("time",), ("time", "Tc"), ("robots",), ("robots", 0),
         ("robots", 1, "start"), ("robots", 0, "radius"), ("radio", "delay"), ("radio", "loss"),
         ("robot_defaults",), ("planner", "knots"), ("goal_tolerance",)]


@settings(max_examples=150, deadline=None)
@given(path=st.sampled_from(PATHS), value=junk)
def test_any_value_anywhere_is_accepted_or_refused_cleanly(path, value):
    doc = {"name": "f", "leader": 1, "time": {"Tc": 0.5}, "radio": {"loss": 0.0},
           "planner": {"knots": 4},
           "robots": [{"id": 1, "start": [0, 0], "goal": [1, 0]}, {"id": 2, "start": [0, 1], "goal": [1, 1]}]}
    target = doc
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    try:
        load_scenario(doc)
    except ScenarioError as exc:
        assert all(p.key and p.message for p in exc.problems)
