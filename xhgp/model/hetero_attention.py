"""Heterogeneous aggregation (the paper's eqs. 1-4): object-level attention per relation, then type-level
attention over {self} + the incoming relations.

Object level, per relation r and destination i (eq. 1): alpha_ij = softmax_j(a_r^T LeakyReLU([W z_i || W z_j]))
over i's neighbours j of relation r; z_i^r = sum_j alpha_ij W z_j. Each relation is a
`torch_geometric.nn.MessagePassing` module, held in a ModuleDict keyed `src__rel__dst`, so that PyG's
explainers can mask its messages. Type level (eqs. 2-4): a score per candidate c in {self, r...}:
s_c = ELU(w_k . K z_c + w_q . Q z_self), softmax over the candidates a node actually has (a relation with no
incoming edge at that node is left out, not averaged in as zeros), and z_i' = ELU(sum_c a_c z_c).

In eval mode, without explanation masks, a layer computes the same numbers with all relations at once
(`HeteroAttentionLayer._all_relations_at_once`): one row-exact product per node type for every weight that
reads it, one gather, softmax and scatter over the edges of all relations. Per relation PyG's `propagate`
costs about a hundred small operations, which is most of a batch-1 forward's time (benchmarks/README.md).
"""

from __future__ import annotations

import torch
from torch import nn
from torch_geometric.nn import MessagePassing
from torch_geometric.utils import softmax

from xhgp.graph_schema import edge_key
from xhgp.model.groups import group_softmax, group_sum
from xhgp.model.rowwise import RowLinear, elu, linear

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
        return self.combine(self.w_self(x), candidates, present)

    def combine(
        self, z_self: torch.Tensor, candidates: list[torch.Tensor], present: list[torch.Tensor]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """`forward` from z_self = w_self(x) [N, C] on."""
        z = torch.stack([z_self, *candidates], dim=1)  # [N, 1 + R, C]
        scores = elu(self.w_k(self.k(z)).squeeze(-1) + self.w_q(self.q(z_self)))  # [N, 1 + R]
        self_col = torch.ones(z_self.shape[0], 1, dtype=torch.bool, device=z_self.device)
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
        explaining = any(module.explain for module in self.relations.values())
        if not self.training and edge_weight is None and not explaining:
            return self._all_relations_at_once(x, edge_index)
        return self._per_relation(x, edge_index, edge_weight)

    def _per_relation(
        self,
        x: dict[str, torch.Tensor],
        edge_index: dict[EdgeType, torch.Tensor],
        edge_weight: dict[EdgeType, torch.Tensor] | None,
    ) -> tuple[dict[str, torch.Tensor], dict]:
        """`forward` one relation module at a time (PyG's `propagate`: what training and explanations use)."""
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

    def _relations_present(self, edge_index: dict[EdgeType, torch.Tensor]) -> list[EdgeType]:
        return [et for et in self.edge_types if et in edge_index and et[2] in self.node_types]

    def _node_products(
        self, x: dict[str, torch.Tensor], relations: list[EdgeType]
    ) -> tuple[torch.Tensor, dict[str, int], dict[str, int], dict]:
        """Every weight that reads a node type's features applied in one row-exact product per type: w_src of
        the relations leaving it, w_dst of those arriving, the type attention's w_self. Returns (table
        [sum_t N_t * width_t, C]: node n of type t, block b at row base_t + n * width_t + b; width per type;
        base per type; block: {(edge type, "src" | "dst"): b, node type: b of w_self})."""
        weights: dict[str, list[torch.Tensor]] = {nt: [] for nt in x}
        block: dict = {}
        for et in relations:
            module = self.relations[edge_key(et)]
            for end, node_type, layer in (("src", et[0], module.w_src), ("dst", et[2], module.w_dst)):
                block[et, end] = len(weights[node_type])
                weights[node_type].append(layer.weight)
        for nt in self.node_types:
            block[nt] = len(weights[nt])
            weights[nt].append(self.types[nt].w_self.weight)
        channels = next(iter(x.values())).shape[1]
        base, tables, offset = {}, [], 0
        for nt, stacked in weights.items():
            if stacked:
                base[nt] = offset
                tables.append(linear(x[nt], torch.cat(stacked)).view(-1, channels))
                offset += x[nt].shape[0] * len(stacked)
        return torch.cat(tables), {nt: len(w) for nt, w in weights.items()}, base, block

    def _all_relations_at_once(
        self, x: dict[str, torch.Tensor], edge_index: dict[EdgeType, torch.Tensor]
    ) -> tuple[dict[str, torch.Tensor], dict]:
        """`forward` in eval mode without edge weights or explanation masks, every relation in one pass:
        the same operations on every element as the per-relation path (tests/model/test_hetero_attention.py
        compares them), in a few dozen operations instead of a few hundred.

        Layout: each node type's features go through one product with every weight that reads them
        (w_src of the relations leaving it, w_dst of those arriving, the type attention's w_self), viewed as
        a table of C-wide rows (node n, block b -> row n * blocks + b); the edges of all relations index that
        table at once, and each (relation, destination node) is one softmax group."""
        relations = self._relations_present(edge_index)
        if not relations:
            return self._per_relation(x, edge_index, None)
        channels = next(iter(x.values())).shape[1]
        table, width, base, block = self._node_products(x, relations)
        device = table.device
        counts = [edge_index[et].shape[1] for et in relations]
        repeats = torch.tensor(counts, device=device)
        groups = [x[et[2]].shape[0] for et in relations]
        group_base = torch.tensor([0, *groups[:-1]], device=device).cumsum(0)
        per_edge = torch.tensor(
            [
                [width[et[0]], base[et[0]] + block[et, "src"], width[et[2]], base[et[2]] + block[et, "dst"]]
                for et in relations
            ],
            device=device,
        ).repeat_interleave(repeats, dim=0)
        rel = torch.arange(len(relations), device=device).repeat_interleave(repeats)
        src, dst = torch.cat([edge_index[et] for et in relations], 1)
        x_j = table[src * per_edge[:, 0] + per_edge[:, 1]]
        x_i = table[dst * per_edge[:, 2] + per_edge[:, 3]]
        attention = torch.stack([self.relations[edge_key(et)].att.weight[0] for et in relations])
        negative_slope = [self.relations[edge_key(et)].negative_slope for et in relations]
        if len(set(negative_slope)) != 1:
            raise ValueError("the relations of a layer must share one negative slope")
        hidden = nn.functional.leaky_relu(torch.cat([x_i, x_j], dim=-1), negative_slope[0])
        score = (hidden * attention[rel]).sum(-1)
        group = dst + group_base[rel]
        total = sum(groups)
        alpha = group_softmax(score, group, total)
        messages = group_sum(alpha.unsqueeze(-1) * x_j, group, total)
        present = torch.bincount(group, minlength=total) > 0

        incoming: dict[str, list[tuple[torch.Tensor, torch.Tensor]]] = {nt: [] for nt in self.node_types}
        object_att = {}
        per_relation = zip(
            relations, messages.split(groups), present.split(groups), alpha.split(counts), strict=True
        )
        for et, relation_messages, relation_present, relation_alpha in per_relation:
            incoming[et[2]].append((relation_messages, relation_present))
            object_att[et] = relation_alpha
        new_x, type_att = dict(x), {}
        for nt in self.node_types:
            n = x[nt].shape[0]
            z_self = table[base[nt] : base[nt] + n * width[nt]].view(n, width[nt], channels)[:, block[nt]]
            z_self = z_self + self.types[nt].w_self.bias
            new_x[nt], type_att[nt] = self.types[nt].combine(
                z_self, [m for m, _ in incoming[nt]], [h for _, h in incoming[nt]]
            )
        return new_x, {"object": object_att, "type": type_att}
