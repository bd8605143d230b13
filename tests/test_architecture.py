"""The shape of the package: the core is pure. (That every scenario key is documented is
tests/test_docs_reference.py's check of the generated docs/scenario.md.)"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]



def test_core_and_metrics_import_without_simpy_yaml_or_matplotlib():
    code = ("import sys\n"
            "for m in ('simpy', 'yaml', 'matplotlib'): sys.modules[m] = None\n"
            "import manet_sim.core.motion, manet_sim.core.trajectory, manet_sim.core.messages\n"
            "import manet_sim.core.geometry, manet_sim.core.streams, manet_sim.metrics\n"
            "import manet_sim.core.routing, manet_sim.core.ordering, manet_sim.core.planner\n"
            "import manet_sim.core.bspline, manet_sim.checks, manet_sim.core.safe_round\n"
            "import manet_sim.core.corridor, manet_sim.core.separation, manet_sim.core.wire\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
