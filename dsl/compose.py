"""`extends`: a scenario file builds on another. Mappings deep-merge (this file wins); `edits` append to the
parent's (the parent's edits run first); any other list replaces the parent's. Positions keep their file."""

from __future__ import annotations

from pathlib import Path

from dsl.validate import validate
from xhgp.problems import Problem, ScenarioError
from xhgp.yaml_source import Positions, Source, load_source

MAX_DEPTH = 8


def _merge(
    parent: object,
    child: object,
    path: tuple,
    positions: Positions,
    parent_pos: Positions,
    child_pos: Positions,
):
    if isinstance(parent, dict) and isinstance(child, dict):
        out = {}
        for key in list(parent) + [k for k in child if k not in parent]:
            if key in child and key in parent:
                out[key] = _merge(parent[key], child[key], (*path, key), positions, parent_pos, child_pos)
            elif key in child:
                out[key] = child[key]
                _copy_positions(child_pos, (*path, key), (*path, key), positions)
            else:
                out[key] = parent[key]
                _copy_positions(parent_pos, (*path, key), (*path, key), positions)
        positions[path] = child_pos.get(path, parent_pos.get(path, ("", 0, 0)))
        return out
    if path == ("edits",) and isinstance(parent, list) and isinstance(child, list):
        _copy_positions(parent_pos, path, path, positions)
        for i in range(len(child)):
            _copy_positions(child_pos, (*path, i), (*path, len(parent) + i), positions)
        return [*parent, *child]
    _copy_positions(child_pos, path, path, positions)
    return child


def _copy_positions(src: Positions, old: tuple, new: tuple, dst: Positions) -> None:
    n = len(old)
    for p, where in src.items():
        if p[:n] == old:
            dst[new + p[n:]] = where


def load_document(path: str | Path, _chain: tuple[Path, ...] = ()) -> Source:
    """A scenario file with its `extends` chain resolved; each file is schema-checked on its own first."""
    path = Path(path)
    source = load_source(path)
    problems = validate(source, allow_refs=True)
    if problems:
        raise ScenarioError(problems)
    parent_name = source.data.get("extends")
    if parent_name is None:
        return source
    line = source.where(("extends",))
    try:
        parent_path = (path.parent / parent_name).resolve()
        exists = parent_path.is_file()
    except (OSError, ValueError, RuntimeError) as exc:  # NUL byte, a name too long, a symlink loop
        raise ScenarioError(
            [Problem(*line, ("extends",), f"cannot use this path ({exc})", found=repr(parent_name)[:80])]
        ) from None
    if parent_path in _chain or parent_path == path.resolve():
        raise ScenarioError(
            [
                Problem(
                    *line,
                    ("extends",),
                    "extends forms a cycle",
                    found=" -> ".join(str(p) for p in (*_chain, parent_path)),
                )
            ]
        )
    if len(_chain) >= MAX_DEPTH:
        raise ScenarioError([Problem(*line, ("extends",), f"extends is nested more than {MAX_DEPTH} deep")])
    if not exists:
        raise ScenarioError(
            [Problem(*line, ("extends",), "the file it extends does not exist", found=str(parent_path))]
        )
    parent = load_document(parent_path, (*_chain, path.resolve()))
    child = {k: v for k, v in source.data.items() if k != "extends"}
    positions: Positions = {}
    merged = _merge(parent.data, child, (), positions, parent.positions, source.positions)
    return Source(str(path), merged, positions)
