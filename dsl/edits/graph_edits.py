"""Graph-level edits, applied to the HeteroData after it is built: `drop_edges` of one relation."""

from __future__ import annotations

from typing import TYPE_CHECKING

from dsl.context import EditContext
from dsl.edit_ops import DropEdges
from dsl.edits.registry import register
from xhgp.graph_schema import EDGE_TYPES

if TYPE_CHECKING:
    from torch_geometric.data import HeteroData


@register(DropEdges, graph=True)
def drop_edges(graph: HeteroData, edit: DropEdges, ctx: EditContext) -> tuple[HeteroData, str]:
    edge_type = next(et for et in EDGE_TYPES if et[1] == edit.relation)
    fraction = edit.fraction
    out = graph.clone()
    store = out[edge_type]
    n = store.edge_index.shape[1]
    import torch

    generator = torch.Generator().manual_seed(int(ctx.rng().integers(2**31)))
    keep = torch.rand(n, generator=generator) >= fraction
    for key, value in list(store.items()):
        store[key] = value[:, keep] if key == "edge_index" else value[keep]
    return (
        out,
        f"edits[{ctx.path[-1]}] drop_edges: dropped {int((~keep).sum())} of {n} {edit.relation} edges",
    )
