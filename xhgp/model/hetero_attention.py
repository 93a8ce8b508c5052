"""Heterogeneous aggregation (the paper's eqs. 1-4): object-level attention per relation, then type-level
attention over {self} + the incoming relations.

Object level, per relation r and destination i (eq. 1): alpha_ij = softmax_j(a_r^T LeakyReLU([W z_i || W z_j]))
over i's neighbours j of relation r; z_i^r = sum_j alpha_ij W z_j. Each relation is a
`torch_geometric.nn.MessagePassing` module, held in a ModuleDict keyed `src__rel__dst`, so that PyG's
explainers can mask its messages. Type level (eqs. 2-4): a score per candidate c in {self, r...}:
s_c = ELU(w_k . K z_c + w_q . Q z_self), softmax over the candidates a node actually has (a relation with no
incoming edge at that node is left out, not averaged in as zeros), and z_i' = ELU(sum_c a_c z_c).
"""

from __future__ import annotations

import torch
from torch import nn
from torch_geometric.nn import MessagePassing
from torch_geometric.utils import softmax

from xhgp.graph_schema import edge_key
from xhgp.model.rowwise import RowLinear, elu

EdgeType = tuple[str, str, str]


class ObjectAttention(MessagePassing):
    """Additive attention of one relation (eq. 1). After a forward, `alpha` holds [E] weights."""

    def __init__(self, channels: int, negative_slope: float = 0.2) -> None:
        super().__init__(aggr="add", node_dim=0)
        self.w_src = RowLinear(channels, channels, bias=False)
        self.w_dst = RowLinear(channels, channels, bias=False)
        self.att = RowLinear(2 * channels, 1, bias=False)
        self.negative_slope = negative_slope
        self.alpha: torch.Tensor | None = None

    def forward(
        self,
        x_src: torch.Tensor,
        x_dst: torch.Tensor,
        edge_index: torch.Tensor,
        edge_weight: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """[N_dst, C]: the attention-weighted sum of transformed source features (0 without neighbours).

        edge_weight: [E] optional, multiplies each message after the softmax (as PyG's explainers' masks do:
        the attention is not renormalised), so explanations can weigh or remove edges differentiably."""
        return self.propagate(
            edge_index,
            x=(self.w_src(x_src), self.w_dst(x_dst)),
            size=(x_src.shape[0], x_dst.shape[0]),
            edge_weight=edge_weight,
        )

    def message(
        self,
        x_j: torch.Tensor,
        x_i: torch.Tensor,
        index: torch.Tensor,
        ptr: torch.Tensor | None,
        size_i: int,
        edge_weight: torch.Tensor | None = None,
    ) -> torch.Tensor:
        score = self.att(
            nn.functional.leaky_relu(torch.cat([x_i, x_j], dim=-1), self.negative_slope)
        ).squeeze(-1)
        alpha = softmax(score, index, ptr, size_i)
        self.alpha = alpha
        out = alpha.unsqueeze(-1) * x_j
        return out if edge_weight is None else out * edge_weight.unsqueeze(-1)


class TypeAttention(nn.Module):
    """Type-level attention over {self} + incoming relations of one node type (eqs. 2-4)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.w_self = RowLinear(channels, channels)
        self.q = RowLinear(channels, channels, bias=False)
        self.k = RowLinear(channels, channels, bias=False)
        self.w_q = RowLinear(channels, 1, bias=False)
        self.w_k = RowLinear(channels, 1, bias=False)

    def forward(
        self, x: torch.Tensor, candidates: list[torch.Tensor], present: list[torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """x: [N, C]; candidates: per relation [N, C]; present: per relation [N] bool (has an incoming edge).

        Returns (new features [N, C], weights [N, 1 + relations]: column 0 is self).
        """
        z_self = self.w_self(x)
        z = torch.stack([z_self, *candidates], dim=1)  # [N, 1 + R, C]
        scores = elu(self.w_k(self.k(z)).squeeze(-1) + self.w_q(self.q(z_self)))  # [N, 1 + R]
        self_col = torch.ones(x.shape[0], 1, dtype=torch.bool, device=x.device)
        valid = torch.cat([self_col, torch.stack(present, dim=1)], dim=1) if present else self_col
        weights = torch.softmax(scores.masked_fill(~valid, float("-inf")), dim=1)
        return elu((weights.unsqueeze(-1) * z).sum(1)), weights


class HeteroAttentionLayer(nn.Module):
    """One layer: object-level attention per relation, type-level attention per destination type."""

    def __init__(self, channels: int, edge_types: tuple[EdgeType, ...], node_types: tuple[str, ...]) -> None:
        super().__init__()
        self.edge_types = edge_types
        self.relations = nn.ModuleDict({edge_key(et): ObjectAttention(channels) for et in edge_types})
        self.types = nn.ModuleDict({nt: TypeAttention(channels) for nt in node_types})
        self.node_types = node_types

    def forward(
        self,
        x: dict[str, torch.Tensor],
        edge_index: dict[EdgeType, torch.Tensor],
        edge_weight: dict[EdgeType, torch.Tensor] | None = None,
    ) -> tuple[dict[str, torch.Tensor], dict]:
        """Returns (new x, attention): attention = {"object": {edge type: [E]}, "type": {node type: [N, 1+R]}}.
        edge_weight: optional [E_t] weights per edge type (see ObjectAttention)."""
        incoming: dict[str, list[tuple[EdgeType, torch.Tensor, torch.Tensor]]] = {
            nt: [] for nt in self.node_types
        }
        object_att = {}
        for et in self.edge_types:
            src, _, dst = et
            if et not in edge_index or dst not in incoming:
                continue
            ei = edge_index[et]
            module = self.relations[edge_key(et)]
            out = module(x[src], x[dst], ei, None if edge_weight is None else edge_weight.get(et))
            has = torch.zeros(x[dst].shape[0], dtype=torch.bool, device=x[dst].device)
            has[ei[1]] = True
            incoming[dst].append((et, out, has))
            object_att[et] = module.alpha if ei.shape[1] else x[dst].new_zeros(0)
        new_x, type_att = dict(x), {}
        for nt in self.node_types:
            cands = [o for _, o, _ in incoming[nt]]
            present = [h for _, _, h in incoming[nt]]
            new_x[nt], type_att[nt] = self.types[nt](x[nt], cands, present)
        return new_x, {"object": object_att, "type": type_att}
