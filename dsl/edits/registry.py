"""The one registry of edit operations: each op's typed class (`dsl.edit_ops.Edit`, with its parsing and its
schema) and the pure function that applies it, (Scene, op, context) -> Scene, keyed by the op's name.

Graph-level operations (acting on the built HeteroData) are registered separately, in GRAPH_EDITS.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from dsl.context import EditContext
from dsl.edit_ops import Edit
from xhgp.data.scene import Scene

SceneEdit = Callable[[Scene, Edit, EditContext], Scene]
SCENE_EDITS: dict[str, SceneEdit] = {}
GRAPH_EDITS: dict[str, Callable] = {}
EDIT_TYPES: dict[str, type[Edit]] = {}  # op name -> its class, in registration order


def register(op_type: type[Edit], graph: bool = False) -> Callable[[Callable], Callable]:
    """Decorator: the function that applies edits of `op_type` (a second one for an op is a programming
    error); registers the op's class in EDIT_TYPES too."""
    table = GRAPH_EDITS if graph else SCENE_EDITS

    def wrap(fn: Callable) -> Callable:
        if op_type.op in EDIT_TYPES:
            raise ValueError(f"edit {op_type.op!r} registered twice")
        EDIT_TYPES[op_type.op] = op_type
        table[op_type.op] = fn
        return fn

    return wrap


def with_provenance(scene: Scene, ctx: EditContext, op: str, summary: str) -> Scene:
    """`scene` with one more provenance line: `edits[i] op: summary`."""
    return replace(scene, provenance=(*scene.provenance, f"edits[{ctx.path[-1]}] {op}: {summary}"))
