"""Running one edit on a hand-built Scene, the way the compiler does."""

from __future__ import annotations

import yaml

import dsl.edits  # noqa: F401
from dsl.context import EditContext
from dsl.edits import parse_edit
from dsl.edits.registry import GRAPH_EDITS, SCENE_EDITS
from xhgp.yaml_source import parse_yaml


def run_edit(scene, edit_yaml: str, seed: int = 0, variant: str = "v0", moved=None):
    """Apply the single edit written in `edit_yaml` (a mapping with `op`) to `scene`."""
    spec = yaml.safe_load(edit_yaml)
    source = parse_yaml(yaml.safe_dump({"version": 1, "edits": [spec]}), "test.yaml")
    ctx = EditContext(source, ("edits", 0), seed, variant, moved=moved if moved is not None else {})
    edit = parse_edit(source.data["edits"][0], ctx)  # raises EditFailed for what needs no Scene
    fn = GRAPH_EDITS.get(edit.op) or SCENE_EDITS[edit.op]
    return fn(scene, edit, ctx)
