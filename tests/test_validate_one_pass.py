"""`manet-sim validate` reports every problem of a file in one run: field
errors and the cross-field checks together, each check skipping only what
needs a broken value."""

import re
import subprocess
import sys

import pytest

from manet_sim import ScenarioError, load_scenario

ALL_AT_ONCE = """\
name: one-pass
leader: 9
time:
  Tc: 3.0
  Tp: 2.0
robots:
  - {id: 1, start: [0.0, 0.0], goal: [8.0, 0.0]}
  - {id: 2, start: [0, 1, 2], goal: [8.0, 2.0]}
  - {id: 1, start: [0.0, 4.0], goal: [8.0, 4.0]}
  - {id: 3, start: [0.0, 6.0], goal: [8.0, 6.0], comm_range: 0.2}
  - {id: 4, start: [0.1, 6.1], goal: [8.0, 8.0]}
radio:
  los: 0.1
"""

# (line, column, key, words of the message): one line each, in this order
EXPECTED = [
    (2, 9, "leader", "expected the id of a robot (1, 2, 1, 3, 4), got 9"),
    (4, 7, "time.Tc", "expected at most Tp (2), got 3"),
    (8, 20, "robots[1].start", "expected 2 numbers, got 3"),
    (9, 10, "robots[2].id", "expected a unique id, got 1 again (first at robots[0])"),
    (10, 62, "robots[3].comm_range", "expected more than the radius sum 0.3"),
    (11, 20, "robots[4].start", "expected at least 0.3 m from robots[3] (id 3)"),
    (13, 3, "radio.los", "unknown key"),
]


def test_validate_prints_field_and_cross_field_problems_in_one_run(write):
    path = write(ALL_AT_ONCE)
    proc = subprocess.run([sys.executable, "-m", "manet_sim", "validate", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == len(EXPECTED), proc.stderr
    for got, (line, col, key, words) in zip(lines, EXPECTED):
        assert got.startswith(f"{path}:{line}:{col}: {key}: "), got
        assert words in got, got
        assert re.fullmatch(r".*: expected .*, got .*|.*: unknown key; .*", got), got


def problems(text: str, write) -> dict[str, str]:
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(text))
    return {p.key: p.message for p in info.value.problems}


TWO_CLOSE = """\
name: t
leader: 1
time: {Tc: 3.0, Tp: soon}
robots:
  - {id: 1, start: [0.0, 0.0], goal: [8.0, 0.0], comm_range: 0.2}
  - {id: 2, start: [0.0, 2.0], goal: [8.0, 0.1]}
"""


def test_a_broken_tp_skips_only_the_tc_check(write):
    found = problems(TWO_CLOSE, write)
    assert found.keys() == {"time.Tp", "robots[0].comm_range", "robots[1].goal"}, found
    assert found["time.Tp"] == "expected a number, got the text 'soon'"


def test_a_broken_default_radius_skips_only_the_checks_needing_radii(write):
    text = TWO_CLOSE.replace("Tp: soon", "Tp: 2.0") + "robot_defaults: {radius: -1}\n"
    found = problems(text, write)
    assert found.keys() == {"time.Tc", "robot_defaults.radius"}, found


def test_a_robot_with_a_broken_start_is_left_out_of_the_overlap_check(write):
    text = ("name: t\nleader: 1\nrobots:\n"
            "  - {id: 1, start: [0.0, 0.0], goal: [8.0, 0.0]}\n"
            "  - {id: 2, start: [0.0, x], goal: [8.0, 2.0]}\n"
            "  - {id: 3, start: [0.0, 0.2], goal: [8.0, 4.0]}\n")
    found = problems(text, write)
    assert found.keys() == {"robots[1].start[1]", "robots[2].start"}, found
    assert "from robots[0]" in found["robots[2].start"]


def test_a_broken_id_skips_the_leader_check_but_not_the_duplicates(write):
    text = ("name: t\nleader: 7\nrobots:\n"
            "  - {id: 1, start: [0.0, 0.0], goal: [8.0, 0.0]}\n"
            "  - {id: [2], start: [0.0, 2.0], goal: [8.0, 2.0]}\n"
            "  - {id: 1, start: [0.0, 4.0], goal: [8.0, 4.0]}\n")
    found = problems(text, write)
    assert found.keys() == {"robots[1].id", "robots[2].id"}, found
    assert "unique" in found["robots[2].id"]
