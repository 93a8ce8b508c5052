"""The edit operations, one module each (its type, parsing, application and schema); importing this package
registers all of them (`registry.py`) and gives the parsing of a file's `edits:`."""

import contextlib

from dsl.context import EditFailed, Located
from dsl.edit_ops import Edit
from dsl.edits import (  # noqa: F401  (registration, in the order of the published schema)
    agent_recall,
    drop_edges,
    drop_lanes,
    history_noise,
    insert_agent,
    lane_recall,
    modify_trajectory,
    remove_agents,
)
from dsl.edits.registry import EDIT_TYPES, GRAPH_EDITS, SCENE_EDITS
from dsl.location import Location
from xhgp.problems import Problem
from xhgp.yaml_source import Source

__all__ = ["EDIT_TYPES", "GRAPH_EDITS", "SCENE_EDITS", "parse_edit", "parse_edits"]


def parse_edits(source: Source, edits: list) -> tuple[tuple[Edit, ...], tuple[Problem, ...]]:
    """Every edit of `edits:` that parses, in file order, and the located problems of those that do not."""
    parsed, problems = [], []
    for i, spec in enumerate(edits):
        at = Located(source, ("edits", i))
        with contextlib.suppress(EditFailed):
            parsed.append(parse_edit(spec, at))
        problems += at.problems
    return tuple(parsed), tuple(problems)


def parse_edit(spec: dict, at: Located) -> Edit:
    """One validated edit mapping as its typed op; raises EditFailed with its problem recorded in `at`."""
    common = {"index": int(at.path[-1]), "location": Location.of(at.source, at.path)}
    return EDIT_TYPES[spec["op"]].parse(spec, at, common)
