"""docs/make_results.py runs end to end and writes the page it promises."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]



def load_script():
    spec = importlib.util.spec_from_file_location("make_results", ROOT / "docs" / "make_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_results_page_on_a_reduced_set(tmp_path):
    make_results = load_script()
    make_results.main(["--out", str(tmp_path), "--scenarios", "paper-4-robots",
                       "--algorithms", "direct,collision-only"])
    page = (tmp_path / "results.md").read_text()
    assert "## paper-4-robots" in page
    rows = [ln for ln in page.splitlines() if ln.startswith("| direct") or ln.startswith("| collision-only")]
    assert len(rows) == 2 and "A1: yes, 9.13 s, 49 %" in rows[1]
    for algorithm in ("direct", "collision-only"):
        for name in ("trajectories.png", "layers.png"):
            figure = tmp_path / "figures" / "paper-4-robots" / algorithm / name
            assert figure.stat().st_size > 5000
            assert f"figures/paper-4-robots/{algorithm}/{name}" in page
    assert "paper-16-robots" in page  # listed as not run


def test_a_difference_from_the_paper_is_explained():
    make_results = load_script()
    summary = {"algorithm": "adaptive", "feasible": False, "collisions": 2, "travel_time_s": None,
               "comm_failure_pct": 0.0, "robots": [{"arrival_s": None}, {"arrival_s": 3.0}]}
    notes = make_results.differences("paper-4-robots", summary)
    assert len(notes) == 1 and "2 collisions" in notes[0] and "1 robots not arrived" in notes[0]
