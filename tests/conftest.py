import manet_sim  # noqa: F401 - first, so that linear algebra runs on one thread
from pathlib import Path

import pytest

# Only fixtures live here. A test module that needs a path works it out from
# its own __file__ (tests/data/small.yaml is the small shared scenario), so
# that it imports under any --import-mode, pythonpath, and with --noconftest.


@pytest.fixture
def write(tmp_path):
    """write(text, name) -> path of a scenario file in a fresh folder."""
    def _write(text: str, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path
    return _write
