"""Reading a scenario file: YAML through PyYAML's *safe* loader, with the line and column of every value.

The document is composed into PyYAML nodes (safe constructors only) and converted by hand, so every path
(`('edits', 2, 'placement')`) keeps the position it came from. Duplicate keys are errors, not silent overrides.
"""

from __future__ import annotations

import re
import stat
from dataclasses import dataclass
from pathlib import Path

import yaml

from xhgp.problems import DocumentPath, Problem, ScenarioError

Positions = dict[DocumentPath, tuple[str, int, int]]  # path -> (file, line, column), 1-based


@dataclass(frozen=True)
class Source:
    """A loaded document, its file name and where each of its values stands (1-based line, column)."""

    file: str
    data: object
    positions: Positions

    def where(self, path: DocumentPath) -> tuple[str, int, int]:
        """(file, line, column) of `path`, or of its nearest located ancestor."""
        path = tuple(path)
        while path and path not in self.positions:
            path = path[:-1]
        return self.positions.get(path, (self.file, 0, 0))

    def problem(self, path: DocumentPath, message: str, **kwargs) -> Problem:
        file, line, column = self.where(path)
        return Problem(file, line, column, tuple(path), message, **kwargs)


PLAIN_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")}
MAX_BYTES = 1_000_000  # a scenario file is a page or two of YAML
MAX_DEPTH = 32  # levels of nested mappings and lists
MAX_VALUES = 50_000  # values after aliases are expanded (a "billion laughs" file stops here, quickly)
MAX_INT_DIGITS = 30

_FLOAT = r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"""


class ScenarioLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2's plain scalars: only true / false are booleans (`off`, `no`, `y`
    stay strings), `1e-1` and `1e3` are numbers, integers are decimal (`010` is 10, `1:30` a string)."""


ScenarioLoader.yaml_implicit_resolvers = {
    first: [
        (tag, regex)
        for tag, regex in resolvers
        if tag not in ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:float", "tag:yaml.org,2002:int")
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
ScenarioLoader.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^[-+]?[0-9]+$"), list("-+0123456789")
)
ScenarioLoader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(_FLOAT), list("-+0123456789."))


def _yaml_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    text = loader.construct_scalar(node).strip()
    digits = text.lstrip("+-")
    if not digits.isdigit():
        raise ValueError(f"{text!r} is not a whole number")
    if len(digits) > MAX_INT_DIGITS:
        raise ValueError(f"a whole number of {len(digits)} digits is out of range")
    return int(text)


def _yaml_bool(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> bool:
    text = loader.construct_scalar(node)
    if text not in ("true", "True", "TRUE", "false", "False", "FALSE"):
        raise ValueError(f"{text!r} is not true or false")
    return text.lower() == "true"


ScenarioLoader.add_constructor("tag:yaml.org,2002:int", _yaml_int)
ScenarioLoader.add_constructor("tag:yaml.org,2002:bool", _yaml_bool)


class _TooBig(Exception):
    def __init__(self, node: yaml.Node, message: str) -> None:
        super().__init__(message)
        self.node = node


@dataclass
class _Budget:
    values: int = 0


def _mark(node: yaml.Node) -> tuple[int, int]:
    return node.start_mark.line + 1, node.start_mark.column + 1


def _scalar(node: yaml.Node, path: DocumentPath, problems: list[Problem], file: str, loader: yaml.SafeLoader):
    try:
        return loader.construct_object(node)
    except (ValueError, KeyError, IndexError, TypeError, OverflowError, yaml.YAMLError) as exc:
        kind = node.tag.rsplit(":", 1)[-1]
        problems.append(
            Problem(
                file,
                *_mark(node),
                path,
                f"cannot read {node.value!r} as {kind}: {exc}",
                hint="write a plain value without a !! tag",
            )
        )
        return None


def _convert(
    node: yaml.Node,
    path: DocumentPath,
    positions: Positions,
    problems: list[Problem],
    file: str,
    loader: yaml.SafeLoader,
    budget: _Budget,
    depth: int = 0,
):
    budget.values += 1
    if budget.values > MAX_VALUES:
        raise _TooBig(node, f"the document expands to more than {MAX_VALUES} values (anchors and aliases?)")
    if depth > MAX_DEPTH:
        raise _TooBig(node, f"the document is nested more than {MAX_DEPTH} levels deep (a recursive alias?)")
    positions[path] = (file, *_mark(node))
    if node.tag not in PLAIN_TAGS:
        problems.append(
            Problem(
                file,
                *_mark(node),
                path,
                f"YAML tag {node.tag!r} is not allowed",
                expected="plain YAML values",
            )
        )
        return None
    if isinstance(node, yaml.MappingNode):
        out = {}
        for key_node, value_node in node.value:
            key = (
                _scalar(key_node, path, problems, file, loader)
                if isinstance(key_node, yaml.ScalarNode)
                else None
            )
            if not isinstance(key, (str, int, float)) or isinstance(key, bool):
                problems.append(
                    Problem(
                        file,
                        *_mark(key_node),
                        path,
                        "mapping keys must be plain words",
                        found=type(key).__name__ if key is not None else "a list or mapping",
                    )
                )
                continue
            key = str(key)
            if key in out:
                problems.append(
                    Problem(
                        file,
                        *_mark(key_node),
                        (*path, key),
                        f"duplicate key {key!r}",
                        suggestion="remove one of them",
                    )
                )
                continue
            out[key] = _convert(
                value_node, (*path, key), positions, problems, file, loader, budget, depth + 1
            )
            positions[(*path, key)] = (file, *_mark(key_node))
        return out
    if isinstance(node, yaml.SequenceNode):
        return [
            _convert(v, (*path, i), positions, problems, file, loader, budget, depth + 1)
            for i, v in enumerate(node.value)
        ]
    return _scalar(node, path, problems, file, loader)


def _check_nesting(text: str, file: str) -> None:
    """Refuse deep nesting from the event stream (iterative) before PyYAML's recursive composer sees it."""
    depth = 0
    for event in yaml.parse(text, Loader=ScenarioLoader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                m = event.start_mark
                raise ScenarioError(
                    [
                        Problem(
                            file,
                            m.line + 1,
                            m.column + 1,
                            (),
                            f"nested more than {MAX_DEPTH} levels deep",
                            hint="a project file (scenario, study, config) needs a few levels; flatten the structure",
                        )
                    ]
                )
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def _syntax_problem(file: str, exc: yaml.YAMLError, text: str) -> Problem:
    if isinstance(exc, yaml.reader.ReaderError):
        before = text[: exc.position]
        line, col = before.count("\n") + 1, exc.position - (before.rfind("\n") + 1) + 1
        return Problem(
            file,
            line,
            col,
            (),
            f"not valid YAML text: character {exc.character!r} is not allowed",
            hint="remove control characters and NUL bytes",
        )
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (0, 0)
        what = " ".join(str(x) for x in (exc.context, exc.problem) if x)
        return Problem(
            file,
            line,
            col,
            (),
            f"not valid YAML: {what or exc}",
            hint="check the indentation and quoting near this line",
        )
    return Problem(file, 0, 0, (), f"not valid YAML: {exc}")


def parse_yaml(text: str, file: str = "<string>") -> Source:
    """Parse YAML text into a Source; syntax errors and oversized documents become one located Problem."""
    if len(text) > MAX_BYTES:
        raise ScenarioError(
            [
                Problem(
                    file,
                    0,
                    0,
                    (),
                    f"the file has {len(text)} characters, more than {MAX_BYTES}",
                    hint="split it, or use sweeps instead of writing variants out",
                )
            ]
        )
    problems: list[Problem] = []
    positions: Positions = {}
    loader = None
    try:
        _check_nesting(text, file)
        loader = ScenarioLoader(text)
        root = loader.get_single_node()
        data = _convert(root, (), positions, problems, file, loader, _Budget()) if root is not None else None
    except _TooBig as exc:
        raise ScenarioError(
            [Problem(file, *_mark(exc.node), (), str(exc), hint="write the values out, without aliases")]
        ) from None
    except yaml.YAMLError as exc:
        raise ScenarioError([_syntax_problem(file, exc, text)]) from None
    except RecursionError:
        raise ScenarioError([Problem(file, 0, 0, (), "the document is nested too deeply")]) from None
    finally:
        if loader is not None:
            loader.dispose()
    if problems:
        raise ScenarioError(problems)
    return Source(file, data, positions)


def load_source(path: str | Path) -> Source:
    """Read and parse a YAML file (scenario, study, training config); a missing, unreadable, oversized or undecodable file, or one that is
    not a regular file (a device such as /dev/zero, a FIFO, a folder), is one clear error."""
    path = Path(path)
    limit = MAX_BYTES * 4  # UTF-8 takes at most 4 bytes a character
    try:
        kind = _not_regular(path.stat().st_mode)
        if kind:
            raise ScenarioError(
                [Problem(str(path), 0, 0, (), f"not a regular file ({kind})", expected="a YAML file")]
            )
        with open(path, "rb") as f:
            raw = f.read(limit + 1)  # never more than the limit, whatever the file claims its size is
    except FileNotFoundError:
        raise ScenarioError([Problem(str(path), 0, 0, (), "file not found")]) from None
    except (OSError, ValueError) as exc:  # no permission, a symlink loop, NUL in the name
        raise ScenarioError([Problem(str(path), 0, 0, (), f"cannot read the file ({exc})")]) from None
    if len(raw) > limit:
        raise ScenarioError(
            [
                Problem(
                    str(path),
                    0,
                    0,
                    (),
                    f"the file has more than {limit} bytes; a scenario file "
                    f"has at most {MAX_BYTES} characters",
                )
            ]
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ScenarioError(
            [
                Problem(
                    str(path),
                    line,
                    column,
                    (),
                    f"byte 0x{raw[exc.start]:02x} is not UTF-8",
                    expected="a file saved as UTF-8",
                )
            ]
        ) from None
    return parse_yaml(text, str(path))


def _not_regular(mode: int) -> str:
    """What a file that is not a regular file is ('' for a regular one)."""
    if stat.S_ISREG(mode):
        return ""
    kinds = [
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ]
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def path_problem(source: Source, path: DocumentPath, value: object) -> Problem | None:
    """A file or folder name given in a document that no operating system accepts (a NUL byte in it)."""
    if isinstance(value, str) and "\0" in value:
        return source.problem(path, "a path cannot hold a NUL byte", found=repr(value)[:80])
    return None
