"""Hostile input: whatever a file holds, the loader accepts it or refuses it
with one line per problem naming the key, exit status 2, no traceback; and
the work is bounded before anything large is built."""

import contextlib
import io
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from manet_sim import ScenarioError, load_scenario
from manet_sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"

PAPER_TEXT = PAPER_4.read_bytes()
LINE = r"(:\d+:\d+)?: \S.*: \S.*"


def validate(data: bytes) -> tuple[int, str]:
    """Run `manet-sim validate` on a file holding ``data``: (status, stderr)."""
    with tempfile.NamedTemporaryFile("wb", suffix=".yaml", delete=False) as fh:
        fh.write(data)
        path = fh.name
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(["validate", path])
    finally:
        os.unlink(path)
    text = err.getvalue()
    assert "Traceback" not in text
    if status == 2:
        lines = text.strip().splitlines()
        assert lines, "exit 2 with nothing said"
        for line in lines:
            assert re.fullmatch(re.escape(path) + LINE, line), line
    else:
        assert status == 0 and text == "", (status, text)
    return status, text


mutation = st.tuples(st.integers(0, len(PAPER_TEXT)), st.integers(0, 12),
                     st.binary(min_size=0, max_size=6) | st.sampled_from(
                         [b"\xff", b"\xc3", b": ", b"- ", b"[", b"{", b"&a ", b"*a", b"!!python/object ",
                          b".nan", b"-.inf", b"1e999", b"-1", b"99999999999999999999", b"\t", b"~",
                          b"\n  ", b"<<: *a"]))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(mutation, min_size=1, max_size=4))
def test_a_mutated_scenario_file_is_accepted_or_refused_in_one_line_per_problem(edits):
    data = PAPER_TEXT
    for at, cut, insert in edits:
        at = min(at, len(data))
        data = data[:at] + insert + data[at + cut:]
    validate(data)


KEYS = ["name", "leader", "seed", "algorithm", "time", "robots", "radio", "planner", "routing",
        "events", "robot_defaults", "goal_tolerance", "description", "Ts", "Tc", "Tp", "t_max",
        "delay", "loss", "burst", "jitter", "model", "id", "start", "goal", "generate", "count",
        "spacing", "fail", "t", "radius", "comm_range", "zz"]
number = st.one_of(st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0, -1, 1e308, -1e-308, 10**6, 2**63]))
leaf = st.one_of(st.none(), st.booleans(), number, st.text(max_size=8),
                 st.sampled_from(["uniform", "exponential", "crossing-columns", "adaptive", "a"]))
document = st.recursive(leaf, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=5),
                                                  inner, max_size=6)), max_leaves=25)


@settings(max_examples=300, deadline=None)
@given(doc=st.dictionaries(st.sampled_from(KEYS), document, max_size=8))
def test_a_random_document_is_accepted_or_refused_with_keys_named(doc):
    try:
        load_scenario(doc)
    except ScenarioError as exc:
        for p in exc.problems:
            assert p.key and p.message and "\n" not in str(p), p


BASE = {"name": "f", "leader": 1,
        "robots": [{"id": 1, "start": [0, 0], "goal": [1, 0]},
                   {"id": 2, "start": [0, 1], "goal": [1, 1]}]}
PATHS = [("radio",), ("radio", "burst"), ("radio", "burst", "p_bad"), ("radio", "burst", "p_good"),
         ("radio", "jitter"), ("radio", "jitter", "model"), ("radio", "jitter", "max"),
         ("radio", "delay", "model"), ("events",), ("robots",), ("robots", 0, "id"),
         ("routing", "timeout"), ("time", "Ts"), ("planner", "wait_fraction")]


@settings(max_examples=300, deadline=None)
@given(path=st.sampled_from(PATHS), value=document)
def test_any_value_at_a_fault_key_is_accepted_or_refused_naming_it(path, value):
    doc = {**BASE, "robots": [dict(r) for r in BASE["robots"]]}
    node = doc
    for part in path[:-1]:
        node = node.setdefault(part, {}) if isinstance(node, dict) else node[part]
    node[path[-1]] = value
    try:
        load_scenario(doc)
    except ScenarioError as exc:
        top = path[0]
        # a robot's id also decides whether the leader names a robot
        allowed = (top, "leader") if top == "robots" else (top,)
        assert any(p.key.split(".")[0].split("[")[0] in allowed
                   for p in exc.problems), exc.problems


def test_a_million_generated_robots_are_refused_by_the_count():
    doc = {**BASE, "robots": {"generate": "grid-shift", "count": 10**6}}
    with pytest.raises(ScenarioError) as err:
        load_scenario(doc)
    (problem,) = err.value.problems
    assert problem.key == "robots.count" and "1 to 10000" in problem.message


def test_an_overlong_robot_list_is_refused_without_reading_its_entries():
    text = b"name: t\nleader: 1\nrobots:\n" + b"- {id: x, bogus: [1, 2]}\n" * 20_000
    status, err = validate(text)
    assert status == 2
    assert err.count("\n") == 1  # entries are not looked at, so no per-entry errors
    assert "robots: expected at most 10000 robots, got 20000; refused" in err


@pytest.mark.parametrize("data, words", [
    (b"\xff\xfe" + PAPER_TEXT, "not UTF-8"),
    (b"a: &x [*x]\n", "recursive alias"),
    (b"[" * 100 + b"]" * 100, "deeper than 64"),
    (b"a: 1\n" * 2 + b"---\nb: 2\n", "(syntax)"),
    (b"x" * (3 * 1024 * 1024), "larger than 2 MiB"),
    (b"", "empty"),
    (b"name: t\nleader: 1\nrobots: [{id: 1, start: [.nan, 0], goal: [1, 1]}]\n", "finite"),
    (b"name: t\nleader: 1\nrobots: [{id: 1, start: [0, 0], goal: [1e999, 1]}]\n", "finite"),
])
def test_malformed_files_get_one_clear_line(data, words):
    status, err = validate(data)
    assert status == 2 and words in err


@pytest.mark.parametrize("args, words", [
    (["run", "nope.yaml"], "no such file"),
    (["run", "scenarios"], "is a folder"),
    (["sweep", "scenarios"], "is a folder"),
    (["run", str(PAPER_4), "--out", str(PAPER_4 / "x")], "cannot create folder"),
    (["run", str(PAPER_4), "--out", str(PAPER_4)], "not a folder"),
    (["run", str(PAPER_4), "--out", "scenarios"], "already holds files"),
    (["sweep", str(ROOT / "scenarios" / "sweeps" / "team-size.yaml"), "--out", "scenarios"],
     "not a sweep's"),
    (["plot", "scenarios"], "not a sweep's results folder"),
    (["run", str(PAPER_4), "--seed", "-3"], "expected a whole number"),
])
def test_cli_refuses_bad_paths_and_arguments_in_one_line(args, words, tmp_path):
    before = sorted(p.name for p in (ROOT / "scenarios").iterdir())
    proc = subprocess.run([sys.executable, "-m", "manet_sim", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert words in proc.stderr and "Traceback" not in proc.stderr
    assert len([line for line in lines if not line.startswith("usage:")]) == 1, proc.stderr
    assert sorted(p.name for p in (ROOT / "scenarios").iterdir()) == before  # nothing written


def test_nan_and_infinity_never_reach_the_simulation():
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ScenarioError):
            load_scenario({**BASE, "time": {"Ts": bad}})
