import manet_sim  # noqa: F401 - first, so that linear algebra runs on one thread
import sys
import textwrap
from pathlib import Path

import pytest

# the tests import the constants below (``from conftest import ROOT``): make
# that work under every --import-mode and whatever pythonpath the run sets,
# since pytest loads this file before it collects them
if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))

ROOT = Path(__file__).resolve().parents[1]
PAPER_4 = ROOT / "scenarios" / "paper-4-robots.yaml"

SMALL = textwrap.dedent("""\
    name: small
    seed: 3
    algorithm: direct
    leader: a
    time:
      t_max: 12.0
      Ts: 0.5
      Tc: 0.5
      Tp: 2.0
    robot_defaults:
      radius: 0.15
      comm_range: 3.0
    robots:
      - {id: a, start: [0.0, 0.0], goal: [4.0, 0.0]}
      - {id: b, start: [0.0, 1.0], goal: [4.0, 1.0]}
      - {id: c, start: [0.0, 2.0], goal: [3.0, 4.0]}
    radio:
      delay: {model: uniform, low: 0.001, high: 0.01}
      loss: 0.1
    """)


@pytest.fixture
def write(tmp_path):
    """write(text, name) -> path of a scenario file in a fresh folder."""
    def _write(text: str, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path
    return _write
