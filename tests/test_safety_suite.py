"""benchmarks/safety.py's choice of layouts (the suite itself is a benchmark, not a test)."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import safety  # noqa: E402


def test_layouts_name_held_out_cases_one_per_seed():
    cases = safety.parse_layouts("random-swap/10/s100-102, grid-flip/36")
    assert [(c.family, c.count, c.seed) for c in cases] == [
        ("random-swap", 10, 100), ("random-swap", 10, 101), ("random-swap", 10, 102),
        ("grid-flip", 36, 0)]
    assert all(c.held_out for c in cases)
    assert [c.label for c in cases][-2:] == ["random-swap/10/s102", "grid-flip/36"]
    mixed = safety.parse_layouts("mixed-team/s600-602")
    assert [(c.seed, c.count) for c in mixed] == [(s, len(safety.mixed_team(s)))
                                                  for s in (600, 601, 602)]
    assert all(c.mixed and c.held_out for c in mixed)
    assert {c.section for c in mixed} == {"mixed-team (held out, seeds 600-602)"}
    assert safety.MIXED[0].section == "mixed-team (held out, seeds 1000-1029)"


@pytest.mark.parametrize("text, says", [
    ("spiral/8", "FAMILY one of"), ("circle-swap", "FAMILY one of"),
    ("random-swap/6/s9-3", "ends before it starts"), ("head-on/4/x1", "FAMILY one of"),
    ("mixed-team/s9-3", "ends before it starts"), ("mixed-team/4", "or mixed-team/sA-B")])
def test_bad_layouts_are_refused_with_what_was_expected(text, says):
    with pytest.raises(ValueError, match=says):
        safety.parse_layouts(text)


def test_bad_layouts_exit_2_before_any_run(capsys):
    with pytest.raises(SystemExit) as stop:
        safety.main(["--layouts", "spiral/8"])
    assert stop.value.code == 2
    assert "--layouts 'spiral/8'" in capsys.readouterr().err


def test_each_kind_of_case_runs_under_its_own_faults():
    names = list(safety.faults(safety.Case("random-swap", 9, 1), 10.0))
    assert len(names) == 9 and safety.BURSTS in names and safety.BRAKE in names

    def ran(case, quick=False):
        return [n for n in names if safety.runs_under(case, n, quick)]
    assert ran(safety.Case("random-swap", 9, 1)) == names
    assert ran(safety.Case("random-swap", 9, 1, held_out=True)) == names[:-1]  # no brake
    assert ran(safety.RADIO_SEEDS[0]) == list(safety.RADIO_FAULTS)
    assert ran(safety.LOSS_SEARCH[0]) == [safety.BURSTS]
    assert ran(safety.Case("circle-swap", 4), quick=True) == list(safety.QUICK_FAULTS)
    assert {c.count for c in safety.LOSS_SEARCH} == {5, 7, 9} and len(safety.LOSS_SEARCH) == 300


def test_a_mixed_team_is_the_same_for_its_seed_with_every_robot_drawn_in_range():
    team = safety.mixed_team(1003)
    assert team == safety.mixed_team(1003) and team != safety.mixed_team(1004)
    assert 3 <= len(team) <= 9
    for r in team:
        assert 0.08 <= r["radius"] <= 0.3 and 0.4 <= r["max_speed"] <= 1.5
        assert 0.4 <= r["max_accel"] <= 2.0 and 2.5 <= r["comm_range"] <= 4.0
    for key in ("start", "goal"):  # 0.1 m apart beyond the radii
        for i, a in enumerate(team):
            for b in team[i + 1:]:
                gap = ((a[key][0] - b[key][0]) ** 2 + (a[key][1] - b[key][1]) ** 2) ** 0.5
                assert gap > a["radius"] + b["radius"] + 0.1 - 1e-3  # less the rounding
    doc = safety.scenario(safety.MIXED[0], {})
    assert doc["robots"] == safety.mixed_team(safety.MIXED[0].seed)
    assert "robot_defaults" not in doc  # every robot brings its own radius


def test_a_robot_whose_goal_a_failed_robot_rests_on_is_told_apart():
    doc = {"name": "covered", "leader": 1, "algorithm": "collision-only",
           "time": {"t_max": 12.0}, "events": [{"t": 0.1, "fail": 2}],
           "robots": [{"id": 1, "start": [0.0, 0.0], "goal": [2.0, 0.0]},
                      # slow: it fails before it leaves robot 1's goal
                      {"id": 2, "start": [2.0, 0.0], "goal": [2.0, 3.0], "max_speed": 0.05},
                      {"id": 3, "start": [0.0, 1.0], "goal": [1.0, 2.0]}]}
    rec = safety.run(doc)
    assert rec["error"] is None and rec["collisions"] == 0
    assert rec["stuck"] == [1] and rec["goal_covered"] == [1]
