"""pytest started from a Python that lacks the project's dependencies (a
bare `pytest` on a machine where the README's install or `.ci/run` made a
virtual environment in this checkout, `.venv` or `.ci-venv`) starts itself
again in that environment, with the same arguments, instead of failing to
import simpy. Where every dependency is there, or neither environment
exists, this does nothing."""

import importlib.util
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
NEEDED = ("numpy", "scipy", "simpy", "networkx", "yaml", "daqp")
ENVIRONMENTS = (".venv", ".ci-venv")
AGAIN = "MANET_SIM_TESTS_RESTARTED"  # set in the restarted run: never twice


def _project_python() -> Path | None:
    if os.environ.get(AGAIN) or all(importlib.util.find_spec(m) for m in NEEDED):
        return None
    for name in ENVIRONMENTS:
        python = ROOT / name / "bin" / "python"
        if python.exists():
            return python
    return None


def pytest_configure(config):
    python = _project_python()
    if python is None:
        return
    capture = config.pluginmanager.getplugin("capturemanager")
    if capture is not None:
        capture.stop_global_capturing()  # give the restarted run the terminal back
    sys.stdout.flush()
    sys.stderr.flush()
    os.environ[AGAIN] = "1"
    os.execv(python, [str(python), "-m", "pytest", *config.invocation_params.args])
