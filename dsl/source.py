"""Reading a scenario file: YAML through PyYAML's *safe* loader, with the line and column of every value.

The document is composed into PyYAML nodes (safe constructors only) and converted by hand, so every path
(`('edits', 2, 'placement')`) keeps the position it came from. Duplicate keys are errors, not silent overrides.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from dsl.errors import Path_, Problem, ScenarioError

Positions = dict[Path_, tuple[str, int, int]]  # path -> (file, line, column), 1-based


@dataclass(frozen=True)
class Source:
    """A loaded document, its file name and where each of its values stands (1-based line, column)."""

    file: str
    data: object
    positions: Positions

    def where(self, path: Path_) -> tuple[str, int, int]:
        """(file, line, column) of `path`, or of its nearest located ancestor."""
        path = tuple(path)
        while path and path not in self.positions:
            path = path[:-1]
        return self.positions.get(path, (self.file, 0, 0))

    def problem(self, path: Path_, message: str, **kwargs) -> Problem:
        file, line, column = self.where(path)
        return Problem(file, line, column, tuple(path), message, **kwargs)


PLAIN_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")}


def _convert(node: yaml.Node, path: Path_, positions: Positions, problems: list[Problem], file: str, loader):
    positions[path] = (file, node.start_mark.line + 1, node.start_mark.column + 1)
    if node.tag not in PLAIN_TAGS:
        problems.append(Problem(file, node.start_mark.line + 1, node.start_mark.column + 1, path,
                                f"YAML tag {node.tag!r} is not allowed", expected="plain YAML values"))  # fmt: skip
        return None
    if isinstance(node, yaml.MappingNode):
        out = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node)
            if not isinstance(key, (str, int, float, bool)) or isinstance(key, bool):
                problems.append(Problem(file, key_node.start_mark.line + 1, key_node.start_mark.column + 1, path,
                                        "mapping keys must be plain words", found=repr(key)))  # fmt: skip
                continue
            key = str(key)
            if key in out:
                problems.append(Problem(file, key_node.start_mark.line + 1, key_node.start_mark.column + 1,
                                        (*path, key), f"duplicate key {key!r}",
                                        suggestion="remove one of them"))  # fmt: skip
                continue
            out[key] = _convert(value_node, (*path, key), positions, problems, file, loader)
            positions[(*path, key)] = (file, key_node.start_mark.line + 1, key_node.start_mark.column + 1)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(v, (*path, i), positions, problems, file, loader) for i, v in enumerate(node.value)]
    return loader.construct_object(node)


def parse_yaml(text: str, file: str = "<string>") -> Source:
    """Parse YAML text into a Source; syntax errors become one located Problem."""
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        problems: list[Problem] = []
        positions: Positions = {}
        data = _convert(root, (), positions, problems, file, loader) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (0, 0)
        raise ScenarioError([Problem(file, line, col, (), f"not valid YAML: {exc.problem or exc}",
                                     suggestion="check indentation and quoting near this line")]) from None  # fmt: skip
    except yaml.YAMLError as exc:
        raise ScenarioError([Problem(file, 0, 0, (), f"not valid YAML: {exc}")]) from None
    finally:
        loader.dispose()
    if problems:
        raise ScenarioError(problems)
    return Source(file, data, positions)


def load_source(path: str | Path) -> Source:
    """Read and parse a scenario file; a missing or unreadable file is one clear error."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError([Problem(str(path), 0, 0, (), "file not found")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([Problem(str(path), 0, 0, (), f"cannot read the file ({exc})")]) from None
    return parse_yaml(text, str(path))
