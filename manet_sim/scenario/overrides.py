"""Scenario keys overridden from outside the file: ``--set KEY=VALUE``.

Keys are dotted as in sweep files (``time.Ts``, ``robots.0.goal``,
``radio.delay``); the value is YAML, read by the scenario files' own parser
(so ``1e-3`` is a number and a duplicate key is refused), and replaces the
whole value at that key. Overrides apply in the order given; a later one of
the same key wins.

The scenario is built from the file's document with the overrides applied,
as a sweep builds each run: a problem at or below an overridden key is
reported at the override (``--set time.Ts=-1: time.Ts: expected a positive
number, got -1.0``), a problem of the file itself where it is in the file.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .errors import Problem, ScenarioError, dotted
from .load import build_scenario
from .model import Scenario
from .sweep_file import _overridden, _under, apply, key_path
from .yaml_source import Document, parse_text, read_document

EXAMPLE = "time.Ts=0.25"


@dataclass(frozen=True)
class Override:
    """One overridden key; ``source`` names it in messages (``--set time.Ts=-1``)."""

    source: str
    key: str
    value: object


def parse_override(text: str, origin: str = "--set") -> Override:
    """``'time.Ts=0.25'`` -> Override(key 'time.Ts', value 0.25); the value is
    the YAML after the first ``=``. ``origin`` is how messages name where the
    text came from. Raises ScenarioError for a text that is not KEY=VALUE."""
    key, eq, raw = text.partition("=")
    source = f"{origin} {text}"

    def refuse(what: str, message: str) -> ScenarioError:
        return ScenarioError([Problem(source if eq else origin, None, None, what, message)])

    if not eq:
        raise refuse(text, f"expected KEY=VALUE, such as {EXAMPLE}")
    if not key or any(not part for part in key.split(".")):
        raise refuse("(key)", f"expected a dotted scenario key before '=', such as {EXAMPLE}")
    if not raw.strip():
        raise refuse(dotted(key_path(key)), "expected a YAML value after '=' (null for none)")
    try:
        doc = parse_text(raw, source)
    except ScenarioError as exc:
        first = exc.problems[0]
        raise refuse(dotted(key_path(key)), f"cannot read the value: {first.message}") from None
    if doc.problems:
        raise refuse(dotted(key_path(key)), f"cannot read the value: {doc.problems[0].message}")
    return Override(source, key, doc.data)


def parse_overrides(texts: Iterable[str], origin: str = "--set") -> list[Override]:
    """parse_override() of each text; one ScenarioError listing every bad one."""
    out, problems = [], []
    for text in texts:
        try:
            out.append(parse_override(text, origin))
        except ScenarioError as exc:
            problems += exc.problems
    if problems:
        raise ScenarioError(problems)
    return out


def with_overrides(base: Document, overrides: Sequence[Override]) -> Scenario:
    """The scenario of ``base`` with ``overrides`` applied. Raises
    ScenarioError: problems caused by an override first, at the override;
    then those of the base file, at their place there (with the overrides
    named when the base file alone does not have them)."""
    if not overrides or not isinstance(base.data, dict):
        return build_scenario(base)
    owners: dict[str, Override] = {}
    for o in overrides:
        owners.pop(o.key, None)  # a later value of a key replaces the earlier, in its place
        owners[o.key] = o
    params = {k: o.value for k, o in owners.items()}
    try:
        merged = apply(base.data, params)
    except KeyError as exc:
        key, why = exc.args
        raise ScenarioError([Problem(owners[key].source, None, None, dotted(key_path(key)),
                                     f"cannot override: {why}")]) from None
    prefixes = sorted(params, key=len, reverse=True)  # the deepest override owns a problem
    marks = {p: m for p, m in base.marks.items() if not _overridden(p, prefixes)}
    key_marks = {p: m for p, m in base.key_marks.items() if not _overridden(p, prefixes)}
    try:
        return build_scenario(Document(base.source, merged, marks, key_marks, list(base.problems)))
    except ScenarioError as exc:
        problems = exc.problems
    ours: list[Problem] = []
    theirs: list[Problem] = []
    base_alone = _problems_of(base)
    context = ", ".join(o.source for o in owners.values())
    for p in problems:
        owner = next((k for k in prefixes if _under(p.key, k)), None)
        if owner is not None:
            ours.append(Problem(owners[owner].source, None, None, p.key, p.message))
        elif str(p) in base_alone:
            theirs.append(p)
        else:
            theirs.append(dataclasses.replace(p, message=f"{p.message} (with {context})"))
    order = list(owners)
    ours.sort(key=lambda p: next(i for i, k in enumerate(order) if owners[k].source == p.source))
    raise ScenarioError(ours + theirs)


def _problems_of(base: Document) -> set[str]:
    """The problems of the base document on its own, as text."""
    try:
        build_scenario(base)
    except ScenarioError as exc:
        return {str(p) for p in exc.problems}
    return set()


def load_with_overrides(path: str, texts: Iterable[str], origin: str = "--set") -> Scenario:
    """Read the scenario file ``path`` and build it with the ``KEY=VALUE``
    overrides ``texts``; raises ScenarioError as with_overrides() does."""
    overrides = parse_overrides(texts, origin)
    return with_overrides(read_document(str(path)), overrides)


def override_text(key: str, value) -> str:
    """``KEY=VALUE`` that parse_override() reads back as ``value``: compact
    YAML flow (JSON is YAML), a string bare when YAML reads it back as the
    same string."""
    if isinstance(value, str) and value == value.strip() and _reads_as(value) == value:
        return f"{key}={value}"
    return f"{key}={json.dumps(value, separators=(',', ':'), ensure_ascii=False)}"


def _reads_as(text: str):
    try:
        doc = parse_text(text, "<value>")
    except ScenarioError:
        return None
    return None if doc.problems else doc.data
