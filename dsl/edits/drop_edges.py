"""`drop_edges`: a graph-level edit, applied to the HeteroData after it is built - a fraction of the edges
of one relation dropped."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit, fraction_between_0_and_1
from dsl.edits.registry import register
from dsl.edits.schema_parts import op_schema, quantity
from xhgp.graph_schema import EDGE_TYPES, RELATIONS

if TYPE_CHECKING:
    from torch_geometric.data import HeteroData


@dataclass(frozen=True, kw_only=True)
class DropEdges(Edit):
    """Graph-level: a `fraction` of the edges of `relation` dropped after the heterograph is built."""

    op: ClassVar[str] = "drop_edges"
    perception: ClassVar[bool] = True
    schema: ClassVar[dict] = op_schema(
        "drop_edges",
        "graph-level: drop edges of a relation after the heterograph is built",
        {
            "relation": {"enum": list(RELATIONS)},
            "fraction": quantity("fraction", "share of the relation's edges dropped"),
        },
        ("relation",),
    )
    relation: str
    fraction: float = 1.0

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> DropEdges:
        """The op of one validated `drop_edges` mapping (`Edit.parse`)."""
        return cls(
            **common,
            relation=str(spec["relation"]),
            fraction=fraction_between_0_and_1(spec, "fraction", at, 1.0),
        )


@register(DropEdges, graph=True)
def drop_edges(graph: HeteroData, edit: DropEdges, ctx: EditContext) -> tuple[HeteroData, str]:
    edge_type = next(et for et in EDGE_TYPES if et[1] == edit.relation)
    fraction = edit.fraction
    out = graph.clone()
    store = out[edge_type]
    n = store.edge_index.shape[1]
    import torch  # here, not at the top: `cf check` loads every edit and must not import torch

    from xhgp.graph import keep_edges

    generator = torch.Generator().manual_seed(int(ctx.rng().integers(2**31)))
    keep = torch.rand(n, generator=generator) >= fraction
    keep_edges(store, keep)
    return (
        out,
        f"edits[{ctx.path[-1]}] drop_edges: dropped {int((~keep).sum())} of {n} {edit.relation} edges",
    )
