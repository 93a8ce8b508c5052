"""Located problems of a file the project reads (scenario, study, training config): file:line:column, the path inside the document, what was expected,
what was found and, where one exists, a suggestion. A stage collects every problem before it stops."""

from __future__ import annotations

from dataclasses import dataclass, field

from xhgp.errors import UserError, suggest

__all__ = ["DocumentPath", "Problem", "ScenarioError", "format_path", "suggest"]

DocumentPath = tuple[str | int, ...]  # keys and list indices from the top of a YAML document


def format_path(path: DocumentPath) -> str:
    """('edits', 2, 'placement', 'distance') -> 'edits[2].placement.distance'."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(document)"


@dataclass(frozen=True)
class Problem:
    """One problem of one file. `severity` is "error" or "warning"."""

    file: str
    line: int  # 1-based; 0 when unknown
    column: int  # 1-based; 0 when unknown
    path: DocumentPath
    message: str
    expected: str | None = None
    found: str | None = None
    suggestion: str | None = None
    severity: str = "error"
    hint: str | None = None  # what to do, when it is not a replacement value

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}:{self.column}" if self.line else self.file
        text = f"{where}: {self.severity}: {format_path(self.path)}: {_cut(self.message)}"
        if self.expected is not None:
            text += f"; expected {_cut(self.expected)}"
        if self.found is not None:
            text += f", found {_cut(self.found)}"
        if self.suggestion:
            text += f" (did you mean {_cut(self.suggestion)}?)"
        if self.hint:
            text += f" - {self.hint}"
        return text


MAX_TEXT = 160  # characters of a message part: values are echoed, never whole
MAX_SHOWN = 50  # problems printed per error; the rest are counted


def _cut(text: str) -> str:
    text = str(text)
    return text if len(text) <= MAX_TEXT else text[: MAX_TEXT - 1] + "…"


@dataclass
class ScenarioError(UserError):
    """All the problems of a file at once; the CLI prints them and exits 2."""

    problems: list[Problem] = field(default_factory=list)

    def __post_init__(self) -> None:
        super().__init__(str(self))

    def __str__(self) -> str:
        errors = [p for p in self.problems if p.severity == "error"]
        shown = [str(p) for p in self.problems[:MAX_SHOWN]]
        if len(self.problems) > MAX_SHOWN:
            shown.append(f"... and {len(self.problems) - MAX_SHOWN} more problems")
        return "\n".join(shown) + f"\n{len(errors)} error(s)"
