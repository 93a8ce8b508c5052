"""The one registry of edit operations: name -> pure function (Scene, spec, context) -> Scene.

Graph-level operations (acting on the built HeteroData) are registered separately, in GRAPH_EDITS.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from dsl.context import EditContext
from xhgp.data.scene import Scene

SceneEdit = Callable[[Scene, dict, EditContext], Scene]
SCENE_EDITS: dict[str, SceneEdit] = {}
GRAPH_EDITS: dict[str, Callable] = {}


def register(name: str, graph: bool = False) -> Callable[[Callable], Callable]:
    """Decorator: add an edit under `name`; a duplicate name is a programming error."""
    table = GRAPH_EDITS if graph else SCENE_EDITS

    def wrap(fn: Callable) -> Callable:
        if name in SCENE_EDITS or name in GRAPH_EDITS:
            raise ValueError(f"edit {name!r} registered twice")
        table[name] = fn
        return fn

    return wrap


def with_provenance(scene: Scene, ctx: EditContext, op: str, summary: str) -> Scene:
    return replace(scene, provenance=(*scene.provenance, f"edits[{ctx.path[-1]}] {op}: {summary}"))
