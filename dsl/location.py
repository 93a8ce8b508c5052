"""Where a value stands in its scenario file."""

from __future__ import annotations

from dataclasses import dataclass

from xhgp.yaml_source import DocumentPath, Source


@dataclass(frozen=True)
class Location:
    """Where a value stands in its file (1-based line and column; 0 where the value has no position)."""

    file: str
    line: int
    column: int

    @classmethod
    def of(cls, source: Source, path: DocumentPath) -> Location:
        return cls(*source.where(path))

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"
