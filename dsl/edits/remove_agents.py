"""`remove_agents`: the selected agents (never the focal one) taken out of the Scene."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import ClassVar

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit, Selector, selector
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import SELECTOR, op_schema
from dsl.selectors import select
from xhgp.data.scene import Scene


@dataclass(frozen=True, kw_only=True)
class RemoveAgents(Edit):
    """The agents `agents` selects, removed."""

    op: ClassVar[str] = "remove_agents"
    schema: ClassVar[dict] = op_schema(
        "remove_agents", "remove the selected agents", {"agents": SELECTOR}, ("agents",)
    )
    agents: Selector

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> RemoveAgents:
        """The op of one validated `remove_agents` mapping (`Edit.parse`)."""
        return cls(**common, agents=selector(spec))


@register(RemoveAgents)
def remove_agents(scene: Scene, edit: RemoveAgents, ctx: EditContext) -> Scene:
    chosen = select(scene, edit.agents, ctx, ("agents",), allow_focal=False)
    ids = {id(a) for a in chosen}
    out = replace(scene, agents=tuple(a for a in scene.agents if id(a) not in ids))
    names = ", ".join(a.instance_token[:12] for a in chosen) or "none"
    return with_provenance(out, ctx, "remove_agents", f"removed {len(chosen)}: {names}")
