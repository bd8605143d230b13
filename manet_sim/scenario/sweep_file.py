"""Sweep files (SPEC §7): a base scenario, overrides by dotted key, seeds.

```yaml
base: paper-4-robots.yaml          # relative to the sweep file
seeds: 3                           # a count (replicates 0, 1, 2), or a list
grid:                              # cartesian product of dotted-key overrides
  time.Ts: [0.25, 0.5, 1.0]
  algorithm: [collision-only, adaptive]
```

Optional keys: ``cases`` (a list of override mappings; each is combined with
every grid point), ``seed`` (the sweep seed, default the base scenario's
``seed``) and ``name`` (default the file's stem).

Every run's scenario is built and checked here, before anything runs; a bad
override is reported at its place in the sweep file, a problem of the base
file at its place there.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from .errors import Path, Problem, ScenarioError, dotted
from .load import build_scenario, describe
from .yaml_source import Document, read_document

SWEEP_KEYS = ("base", "seeds", "seed", "grid", "cases", "name")
MAX_RUNS = 1_000_000  # a sweep larger than this is refused before it is expanded
MAX_SEEDS = 100_000


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: what it overrides, which replicate, its seed."""

    run_id: str
    params: dict  # dotted key -> value, in the sweep file's order
    replicate: int
    seed: int  # the scenario seed of this run, derived from the sweep seed and run_id
    data: dict  # the base document with the overrides applied
    source: str  # the base file, for messages

    def task(self) -> tuple[str, dict]:
        """What a worker needs: plain data only."""
        data = dict(self.data)
        data["seed"] = self.seed
        return self.source, data


@dataclass(frozen=True)
class Sweep:
    source: str
    name: str
    base: str
    sweep_seed: int
    keys: tuple[str, ...]  # every overridden key, in order of appearance
    runs: tuple[RunSpec, ...]
    base_digest: str  # of the base document and the sweep seed: guards a resumed folder


def run_id(params: dict, replicate: int) -> str:
    """Stable: the same overrides and replicate give the same id anywhere."""
    text = json.dumps({"params": params, "replicate": replicate}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def derive_seed(sweep_seed: int, rid: str) -> int:
    """The run's scenario seed: a SeedSequence of the sweep seed and the run id."""
    state = np.random.SeedSequence([sweep_seed, int(rid, 16)]).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))  # below 2**63, as scenario seeds must be


def key_path(key: str) -> Path:
    """'robots.0.goal' -> ('robots', 0, 'goal')."""
    return tuple(int(p) if p.isdigit() else p for p in key.split("."))


def apply(data: dict, params: dict) -> dict:
    """A copy of ``data`` with each dotted key set; raises KeyError(key, why)
    when a key runs through something that is not a mapping or list."""
    out = copy.deepcopy(data)
    for key, value in params.items():
        node = out
        path = key_path(key)
        for i, part in enumerate(path[:-1]):
            if isinstance(node, dict):
                node = node.setdefault(part, {})
            elif isinstance(node, list) and isinstance(part, int) and part < len(node):
                node = node[part]
            else:
                raise KeyError(key, f"{'.'.join(map(str, path[:i]))} holds "
                                    f"{describe(node)}, which has no key {part!r}")
        last = path[-1]
        if isinstance(node, dict):
            node[last] = copy.deepcopy(value)
        elif isinstance(node, list) and isinstance(last, int) and last < len(node):
            node[last] = copy.deepcopy(value)
        else:
            raise KeyError(key, f"{'.'.join(map(str, path[:-1]))} holds {describe(node)}, "
                                f"which has no key {last!r}")
    return out


def load_sweep(path: str) -> Sweep:
    """Read a sweep file and check every run it describes; raise ScenarioError
    listing every problem (each at its place in the sweep or the base file)."""
    doc = read_document(str(path))
    reader = _SweepReader(doc)
    sweep = reader.read()
    if reader.problems:
        raise ScenarioError(sorted(_unique(reader.problems), key=lambda p: (p.source != doc.source,
                                                                            p.line or 0)))
    return sweep


def _unique(problems):
    seen, out = set(), []
    for p in problems:
        if str(p) not in seen:
            seen.add(str(p))
            out.append(p)
    return out


class _SweepReader:
    def __init__(self, doc: Document):
        self.doc = doc
        self.problems: list[Problem] = list(doc.problems)

    def fail(self, path: Path, message: str, *, at_key: bool = False) -> None:
        self.problems.append(self.doc.problem(path, message, at_key=at_key))

    def read(self) -> Sweep | None:
        data = self.doc.data
        if not isinstance(data, dict):
            self.fail((), f"expected a mapping of sweep keys ({', '.join(SWEEP_KEYS)}), "
                          f"got {describe(data)}")
            return None
        for k in data:
            if k not in SWEEP_KEYS:
                self.fail((k,), f"unknown key; expected one of: {', '.join(SWEEP_KEYS)}",
                          at_key=True)
        base_doc = self.base(data)
        replicates = self.seeds(data.get("seeds", 1))
        axes = self.grid(data.get("grid", {}))
        cases = self.cases(data.get("cases", [{}]))
        name = data.get("name", FilePath(self.doc.source).stem)
        if not isinstance(name, str) or not name:
            self.fail(("name",), f"expected a non-empty name, got {describe(name)}")
        sweep_seed = data.get("seed")
        if sweep_seed is not None and (isinstance(sweep_seed, bool)
                                       or not isinstance(sweep_seed, int)
                                       or not 0 <= sweep_seed < 2**63):
            self.fail(("seed",), f"expected a whole number in [0, 2**63), got {describe(sweep_seed)}")
        if self.problems or base_doc is None:
            return None
        if sweep_seed is None:
            base_seed = base_doc.data.get("seed", 0) if isinstance(base_doc.data, dict) else 0
            sweep_seed = base_seed if isinstance(base_seed, int) and base_seed >= 0 else 0
        total = len(replicates) * len(cases)
        for _, values in axes:
            total *= len(values)
        if total > MAX_RUNS:
            self.fail(("grid",), f"expected at most {MAX_RUNS} runs, got {total}; refused")
            return None
        keys = list(dict.fromkeys([k for k, _ in axes] + [k for c, _ in cases for k in c]))
        runs = []
        checked: set[str] = set()
        for (case, case_at), point in itertools.product(
                cases, itertools.product(*[list(enumerate(v)) for _, v in axes])):
            params = dict(case)
            where = {k: ("cases", case_at, k) for k in case}
            for (k, _), (i, value) in zip(axes, point):
                params[k] = value
                where[k] = ("grid", k, i)
            merged = self.check_run(base_doc, params, where, checked)
            if merged is None:
                continue
            for replicate in replicates:
                rid = run_id(params, replicate)
                runs.append(RunSpec(rid, params, replicate, derive_seed(sweep_seed, rid),
                                    merged, base_doc.source))
        if self.problems:
            return None
        digest = hashlib.sha256(json.dumps([base_doc.data, sweep_seed], sort_keys=True,
                                           default=str).encode()).hexdigest()[:16]
        return Sweep(self.doc.source, name, base_doc.source, sweep_seed, tuple(keys),
                     tuple(runs), digest)

    def base(self, data: dict) -> Document | None:
        if "base" not in data:
            line, col = self.doc.where((), at_key=True)
            self.problems.append(Problem(self.doc.source, line, col, "base",
                                         "missing required key (the base scenario file)"))
            return None
        base = data["base"]
        if not isinstance(base, str) or not base:
            self.fail(("base",), f"expected a scenario file name, got {describe(base)}")
            return None
        path = FilePath(self.doc.source).parent / base
        try:
            return read_document(str(path))
        except ScenarioError as exc:
            self.problems.extend(exc.problems)
            return None

    def seeds(self, value) -> list[int]:
        if isinstance(value, int) and not isinstance(value, bool):
            if 1 <= value <= MAX_SEEDS:
                return list(range(value))
            self.fail(("seeds",), f"expected a count from 1 to {MAX_SEEDS}, got {describe(value)}")
            return []
        if isinstance(value, list) and value and all(
                isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63 for s in value):
            if len(set(value)) != len(value):
                self.fail(("seeds",), "expected each seed once, got a repeat")
            return list(value)
        self.fail(("seeds",), f"expected a count, or a non-empty list of whole numbers >= 0, "
                              f"got {describe(value)}")
        return []

    def override_key(self, key, path: Path) -> bool:
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            self.fail(path, f"expected a dotted scenario key such as time.Ts, got {describe(key)}",
                      at_key=True)
            return False
        if key == "seed":
            self.fail(path, "the seed of each run is derived from the sweep seed; "
                            "set 'seeds' or 'seed' in the sweep file instead", at_key=True)
            return False
        return True

    def grid(self, value) -> list[tuple[str, list]]:
        if not isinstance(value, dict):
            self.fail(("grid",), f"expected a mapping of dotted keys to lists, got {describe(value)}")
            return []
        axes = []
        for k, values in value.items():
            if not self.override_key(k, ("grid", k)):
                continue
            if not isinstance(values, list) or not values:
                self.fail(("grid", k), f"expected a non-empty list of values, got {describe(values)}")
                continue
            axes.append((k, values))
        return axes

    def cases(self, value) -> list[tuple[dict, int]]:
        if not isinstance(value, list) or not value:
            self.fail(("cases",), f"expected a non-empty list of override mappings, "
                                  f"got {describe(value)}")
            return []
        out = []
        for i, case in enumerate(value):
            if not isinstance(case, dict):
                self.fail(("cases", i), f"expected a mapping of dotted keys to values, "
                                        f"got {describe(case)}")
                continue
            if all(self.override_key(k, ("cases", i, k)) for k in case):
                out.append((case, i))
        return out

    def check_run(self, base: Document, params: dict, where: dict, checked: set) -> dict | None:
        """Build the run's scenario; report its problems where they come from:
        at the override in the sweep file when one is to blame, else in the
        base file, naming the overrides of the run."""
        try:
            merged = apply(base.data, params)
        except KeyError as exc:
            key, why = exc.args
            self.problems.append(self._at(where[key], key, f"cannot override: {why}"))
            return None
        signature = json.dumps(params, sort_keys=True, default=str)
        if signature in checked:
            return merged
        checked.add(signature)
        prefixes = sorted(params, key=len, reverse=True)
        marks = {p: m for p, m in base.marks.items() if not _overridden(p, prefixes)}
        key_marks = {p: m for p, m in base.key_marks.items() if not _overridden(p, prefixes)}
        try:
            build_scenario(Document(base.source, merged, marks, key_marks, list(base.problems)))
        except ScenarioError as exc:
            context = ", ".join(f"{k}={v!r}" for k, v in params.items())
            for p in exc.problems:
                owner = next((k for k in prefixes if _under(p.key, k)), None)
                if owner is not None:
                    self.problems.append(self._at(where[owner], p.key, p.message))
                elif params:
                    self.problems.append(dataclasses.replace(
                        p, message=f"{p.message} (in the run with {context})"))
                else:
                    self.problems.append(p)
            return None
        return merged

    def _at(self, path: Path, key: str, message: str) -> Problem:
        """A problem of scenario key ``key`` caused by the override at ``path``."""
        line, col = self.doc.where(path)
        return Problem(self.doc.source, line, col, dotted(path),
                       message if _dotted_of(path[-2] if path[0] == "grid" else path[-1]) == key
                       else f"{key}: {message}")


def _dotted_of(key: str) -> str:
    return dotted(key_path(key))


def _under(problem_key: str, override: str) -> bool:
    """The problem is at the overridden key, below it, or at a mapping the
    override created on its way down."""
    k = _dotted_of(override)
    return any(a == b or a.startswith(b + ".") or a.startswith(b + "[")
               for a, b in ((problem_key, k), (k, problem_key)))


def _overridden(path: tuple, prefixes: list[str]) -> bool:
    return any(path[:len(key_path(k))] == key_path(k) for k in prefixes)
