"""Problems found in an input file, each with its exact location."""

from __future__ import annotations

from dataclasses import dataclass

Path = tuple  # of str keys and int list indices


def dotted(path: Path) -> str:
    """('robots', 2, 'start') -> 'robots[2].start'."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(document)"


@dataclass(frozen=True)
class Problem:
    source: str
    line: int | None
    column: int | None
    key: str
    message: str

    def __str__(self) -> str:
        where = self.source
        if self.line is not None:
            where += f":{self.line}:{self.column}"
        return f"{where}: {self.key}: {self.message}".replace("\n", " ")  # one line each


class ScenarioError(ValueError):
    """Bad input: one or more problems, each naming file, line, column and key."""

    def __init__(self, problems: list[Problem]):
        if not problems:
            raise ValueError("ScenarioError needs at least one problem")
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))
