"""YAML text in, plain data plus the location of every key and value out.

This is the only module that parses YAML. It rejects what a plain
``yaml.safe_load`` would silently accept: duplicate keys, non-string keys,
recursive aliases, several documents; and it bounds the work so that a
hostile file is refused quickly instead of exhausting the machine.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import yaml

from .errors import Path, Problem, ScenarioError, dotted
from .model import MAX_ROBOTS

MAX_FILE_BYTES = 2 * 1024 * 1024  # 10 000 robots written out take about 0.6 MiB
MAX_NODES = 500_000
MAX_DEPTH = 64

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class Refused:
    """Stands for a value refused while parsing (its problem is recorded):
    a list longer than its limit is not built at all."""

    def __init__(self, length: int):
        self.length = length

    def __repr__(self) -> str:
        return f"<refused list of {self.length}>"


LIST_LIMITS = {("robots",): (MAX_ROBOTS, "robots")}  # path -> (longest, what the entries are)


class _Loader(_Base):  # type: ignore[misc, valid-type]
    """SafeLoader that also reads YAML 1.2 floats such as ``1e-3``."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


@dataclass
class Document:
    """Parsed data with locations: ``marks[path]`` is the value's (line, column),
    ``key_marks[path]`` the (line, column) of the key that holds it (1-based)."""

    source: str
    data: object
    marks: dict = field(default_factory=dict)
    key_marks: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)  # found while parsing: duplicate keys etc.

    def where(self, path: Path, *, at_key: bool = False) -> tuple[int | None, int | None]:
        """Location of ``path``, or of its nearest located ancestor."""
        table = self.key_marks if at_key else self.marks
        p = tuple(path)
        while True:
            if p in table:
                return table[p]
            if at_key and p in self.marks:
                return self.marks[p]
            if not p:
                return (None, None)
            p = p[:-1]

    def problem(self, path: Path, message: str, *, at_key: bool = False) -> Problem:
        line, col = self.where(path, at_key=at_key)
        return Problem(self.source, line, col, dotted(path), message)


def read_document(path: str) -> Document:
    """Read and parse ``path``; raise ScenarioError for every way it can be bad."""
    def fail(message: str, line: int | None = None, col: int | None = None) -> ScenarioError:
        return ScenarioError([Problem(path, line, col, "(file)", message)])

    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise fail("no such file") from None
    except IsADirectoryError:
        raise fail("is a folder, expected a scenario file") from None
    except PermissionError:
        raise fail("not readable (permission denied)") from None
    except OSError as exc:
        raise fail(f"cannot be read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise fail(f"larger than {MAX_FILE_BYTES // (1024 * 1024)} MiB; refused")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise fail(f"not UTF-8 text (byte 0x{raw[exc.start]:02x})", line, col) from None
    return parse_text(text, path)


def parse_text(text: str, source: str) -> Document:
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or exc.context or "invalid YAML"
        line, col = (mark.line + 1, mark.column + 1) if mark else (None, None)
        raise ScenarioError([Problem(source, line, col, "(syntax)", f"YAML syntax error: {what}")]) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow
        line = text.count("\n", 0, exc.position) + 1
        col = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise ScenarioError([Problem(source, line, col, "(syntax)",
                                     f"character #x{exc.character:04x} is not allowed in YAML")]) from None
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ScenarioError([Problem(source, None, None, "(syntax)", f"YAML error: {first}")]) from None
    except RecursionError:
        raise ScenarioError([Problem(source, None, None, "(syntax)", f"nested deeper than {MAX_DEPTH} levels; refused")]) from None
    if node is None:
        raise ScenarioError([Problem(source, 1, 1, "(document)", "file is empty, expected a mapping of scenario keys")])
    doc = Document(source, None)
    builder = _Builder(doc)
    doc.data = builder.build(node, (), 0)
    doc.problems = builder.problems
    return doc


class _Builder:
    """Turns a composed node tree into plain Python data, recording marks."""

    def __init__(self, doc: Document):
        self.doc = doc
        self.problems: list[Problem] = []
        self.count = 0
        self.active: set[int] = set()
        self.scalars = yaml.constructor.SafeConstructor()

    def _loc(self, node) -> tuple[int, int]:
        return (node.start_mark.line + 1, node.start_mark.column + 1)

    def _fail(self, node, path: Path, message: str) -> None:
        line, col = self._loc(node)
        self.problems.append(Problem(self.doc.source, line, col, dotted(path), message))

    def build(self, node, path: Path, depth: int):
        self.count += 1
        if self.count > MAX_NODES:
            if self.count == MAX_NODES + 1:
                self._fail(node, path, f"more than {MAX_NODES} YAML values (aliases included); refused")
            return None
        if depth > MAX_DEPTH:
            self._fail(node, path, f"nested deeper than {MAX_DEPTH} levels; refused")
            return None
        if id(node) in self.active:
            self._fail(node, path, "recursive alias; refused")
            return None
        self.doc.marks.setdefault(path, self._loc(node))
        if isinstance(node, yaml.ScalarNode):
            try:
                return self.scalars.construct_object(node, deep=True)
            except yaml.YAMLError as exc:
                self._fail(node, path, f"cannot read value: {getattr(exc, 'problem', exc)}")
                return None
        self.active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                limit, what = LIST_LIMITS.get(path, (None, ""))
                if limit is not None and len(node.value) > limit:
                    self._fail(node, path, f"expected at most {limit} {what}, got "
                                           f"{len(node.value)}; refused")
                    return Refused(len(node.value))
                return [self.build(item, path + (i,), depth + 1) for i, item in enumerate(node.value)]
            return self._mapping(node, path, depth)
        finally:
            self.active.discard(id(node))

    def _mapping(self, node, path: Path, depth: int) -> dict:
        out: dict = {}
        first_line: dict = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                self._fail(key_node, path, "expected a plain key, got a collection")
                continue
            try:
                k = self.scalars.construct_object(key_node)
            except yaml.YAMLError:
                k = key_node.value
            if key_node.tag == "tag:yaml.org,2002:merge":
                self._fail(key_node, path, "merge keys (<<) are not supported")
                continue
            if not isinstance(k, str):
                k = str(key_node.value)
            child = path + (k,)
            if k in out:
                self._fail(key_node, child, f"duplicate key (first given at line {first_line[k]})")
                continue
            first_line[k] = key_node.start_mark.line + 1
            self.doc.key_marks[child] = self._loc(key_node)
            out[k] = self.build(value_node, child, depth + 1)
        return out
