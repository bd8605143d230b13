"""What produced a run: versions, platform, BLAS kernel, command line, commit.

Written into every summary.json (SPEC §9) so that a colleague can tell
whether two runs are comparable: the planner's floating point differs in the
last bits between OpenBLAS kernels, and a run from a modified checkout is not
the run of its commit. Nothing here raises; what cannot be found is None.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from . import __version__

PACKAGES = ("numpy", "scipy", "simpy", "networkx", "pyyaml")
ENV_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
GIT_TIMEOUT = 2.0  # s per git command: provenance must never hold a run up
BLAS_KEYS = ("internal_api", "version", "architecture", "num_threads")


def collect(argv: list[str] | None = None) -> dict:
    """The provenance object of summary.json; ``argv`` defaults to sys.argv.

    The parts that cannot change within a process are looked up once, so
    every call after the first is cheap.
    """
    return {
        "manet_sim": __version__,
        "git": _git(),
        "python": platform.python_version(),
        "packages": dict(_packages()),
        "platform": dict(_platform()),
        "blas": None if _blas() is None else [dict(lib) for lib in _blas()],
        "command": list(sys.argv if argv is None else argv),
        "env": {k: os.environ[k] for k in ENV_VARS if k in os.environ},
    }


@functools.lru_cache(maxsize=1)
def _packages() -> tuple:
    out = []
    for name in PACKAGES:
        try:
            out.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            out.append((name, None))
    return tuple(out)


@functools.lru_cache(maxsize=1)
def _platform() -> tuple:
    return (("name", platform.platform()), ("machine", platform.machine()))


@functools.lru_cache(maxsize=1)
def _blas() -> tuple | None:
    """One entry per BLAS library loaded, as threadpoolctl reports it; numpy's
    and scipy's are loaded first, so the answer does not depend on which parts
    of the package the run happened to use."""
    try:
        import numpy  # noqa: F401
        import scipy.linalg  # noqa: F401
        from threadpoolctl import threadpool_info
        libs = [lib for lib in threadpool_info() if lib.get("user_api") == "blas"]
    except Exception:  # noqa: BLE001 - an unknown BLAS must not stop a run
        return None
    out = []
    for lib in libs:
        entry = [(k, lib.get(k)) for k in BLAS_KEYS]
        entry.append(("filepath", os.path.basename(lib.get("filepath") or "") or None))
        out.append(tuple(entry))
    return tuple(out)


@functools.lru_cache(maxsize=1)
def _git_cached() -> tuple | None:
    package = Path(__file__).resolve().parent
    top = _git_output(package, "rev-parse", "--show-toplevel")
    # only a checkout of this project counts, not a repository the package
    # happens to be installed under (a virtualenv inside some other repo)
    if top is None or Path(top).resolve() != package.parent:
        return None
    commit = _git_output(package, "rev-parse", "HEAD")
    if commit is None:
        return None
    status = _git_output(package, "--no-optional-locks", "status", "--porcelain")
    return (("commit", commit), ("dirty", None if status is None else status != ""))


def _git() -> dict | None:
    found = _git_cached()
    return None if found is None else dict(found)


def _git_output(where: Path, *args: str) -> str | None:
    """stdout of ``git ARGS`` run in ``where``, stripped; None on any failure."""
    # a GIT_DIR set by a hook or a wrapper would point git at another repository
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}
    try:
        done = subprocess.run(["git", *args], cwd=where, env=env, capture_output=True,
                              text=True, timeout=GIT_TIMEOUT, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None
