"""Path attention and the latent-variable decoder (PGP's).

For each unique sampled traversal, the focal agent attends over the encodings of the lane nodes on it (with
a step positional encoding); the context, the focal encoding and a latent z ~ N(0, I) give one 12 x 2
trajectory per sample.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from xhgp.constants import FUTURE_FRAMES
from xhgp.model.gather import rows_at
from xhgp.model.rowwise import RowLinear, linear


def positional_encoding(steps: int, channels: int) -> torch.Tensor:
    """[steps, channels] sinusoidal encoding of the step along a traversal."""
    pos = torch.arange(steps, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, channels, 2, dtype=torch.float32) * (-math.log(10000.0) / channels))
    pe = torch.zeros(steps, channels)
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div)
    return pe


class PathAttention(nn.Module):
    """The focal agent's attention over the lane nodes of each distinct path: PGP's query / key / value
    layers followed by `nn.MultiheadAttention` (their parameters and state-dict keys), one query per path.

    The key (and value) of a path's step t on node j is in_proj(key(node_j + pe_t)): two affine maps of a
    sum, so it is computed as one folded map of node_j, once per lane node, plus the same map of pe_t, once
    per step, and gathered per path - instead of two products per path and step. Products are row-exact in
    eval mode (`rowwise.linear`)."""

    def __init__(self, focal: int, node: int, size: int, heads: int, max_steps: int) -> None:
        super().__init__()
        self.query = RowLinear(focal, size)
        self.key = RowLinear(node, size)
        self.value = RowLinear(node, size)
        self.attention = nn.MultiheadAttention(size, heads, batch_first=True)
        self.register_buffer("pe", positional_encoding(max_steps, node), persistent=False)

    def _folded(self, layer: nn.Linear, index: int) -> tuple[torch.Tensor, torch.Tensor]:
        """in_proj part `index` (0 query, 1 key, 2 value) applied after `layer`, as one weight and bias."""
        size = self.attention.embed_dim
        w_in = self.attention.in_proj_weight[index * size : (index + 1) * size]
        b_in = self.attention.in_proj_bias[index * size : (index + 1) * size]
        return w_in @ layer.weight, w_in @ layer.bias + b_in

    def forward(
        self,
        focal: torch.Tensor,
        nodes: torch.Tensor,
        sequences: torch.Tensor,
        path_graph: torch.Tensor,
        node_graph: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """focal: [B, F] the focal encoding of each graph; nodes: [N, C] lane node encodings; sequences:
        [U, T] long, each path's node per step (-1 = none); path_graph [U], node_graph [N]: the graph of each
        path and of each node (a path visits its own graph's nodes). Returns (context [U, size], weights
        [U, T] averaged over heads).

        A step's score depends on its node, its step and its graph's query only, so when the batch has
        fewer (node, step) pairs than (path, step) pairs (many distinct paths: untrained weights, a batch of
        one) the scores and the values are computed once per (node, step) and gathered per path, with the
        same operations on the same numbers as per path (the same result, tests/model/test_rowwise.py)."""
        exact = not self.training
        padding = sequences < 0
        padding[padding.all(1), 0] = False  # a path with no node attends to one zero node instead of nothing
        table = torch.cat([nodes, nodes.new_zeros(1, nodes.shape[1])])  # row N: no node
        index = sequences.masked_fill(sequences < 0, nodes.shape[0])
        steps = self.pe[: sequences.shape[1]]
        w_q, b_q = self._folded(self.query, 0)
        query = linear(focal, w_q, b_q, exact=exact)  # [B, E]: one query per graph
        parts = []
        for layer, part in ((self.key, 1), (self.value, 2)):
            w, b = self._folded(layer, part)
            parts.append((linear(table, w, exact=exact), linear(steps, w, b, exact=exact)))
        (key_nodes, key_steps), (value_nodes, value_steps) = parts
        if not exact:
            scores = self._scores_split(query, key_nodes, key_steps, index, path_graph, node_graph)
            weights = self._weights(scores, padding)
            return self._project(self._context_split(weights, value_nodes, value_steps, index), weights)
        if nodes.shape[0] + focal.shape[0] < sequences.shape[0]:
            scores = self._scores_per_node(query, key_nodes, key_steps, index, path_graph, node_graph)
        else:
            scores = self._scores(rows_at(query, path_graph), rows_at(key_nodes, index) + key_steps)
        if nodes.shape[0] + 1 < sequences.shape[0]:  # each (node, step)'s value added once
            values = _at_steps(value_nodes.unsqueeze(1) + value_steps, index)
        else:
            values = rows_at(value_nodes, index) + value_steps
        weights = self._weights(scores, padding)
        u, t = values.shape[:2]
        v = values.view(u, t, self.attention.num_heads, -1).transpose(1, 2)
        return self._project((weights.unsqueeze(-1) * v).sum(2).reshape(u, -1), weights)

    def _scores(self, query: torch.Tensor, key: torch.Tensor) -> torch.Tensor:
        """Scaled dot products [R, heads, T] of query [R, E] with its row's keys [R, T, E] (projected)."""
        heads, per_head = self.attention.num_heads, self.attention.embed_dim // self.attention.num_heads
        r, t = key.shape[:2]
        q = query.view(r, heads, 1, per_head)
        k = key.view(r, t, heads, per_head).transpose(1, 2)
        return (q * k).sum(-1) / math.sqrt(per_head)

    def _scores_split(
        self,
        query: torch.Tensor,
        key_nodes: torch.Tensor,
        key_steps: torch.Tensor,
        index: torch.Tensor,
        path_graph: torch.Tensor,
        node_graph: torch.Tensor,
    ) -> torch.Tensor:
        """`_scores` [U, heads, T] as (query . key of the node) + (query . key of the step): each term once
        per node and once per (graph, step), then gathered per path, instead of a product per (path, step)
        and channel. The same sums in another order; training's way (its backward is a fraction of the
        per-path one), while inference keeps the row-exact order."""
        n, b = key_nodes.shape[0] - 1, query.shape[0]
        heads, per_head = self.attention.num_heads, self.attention.embed_dim // self.attention.num_heads
        node_query = rows_at(query, node_graph).view(n, heads, per_head)
        per_node = (node_query * key_nodes[:n].view(n, heads, per_head)).sum(-1)  # [N, heads]
        per_node = torch.cat([per_node, per_node.new_zeros(1, heads)])  # row N: no node
        t = key_steps.shape[0]
        per_step = torch.einsum(
            "bhd,thd->bht", query.view(b, heads, per_head), key_steps.view(t, heads, per_head)
        )
        scores = rows_at(per_node, index).transpose(1, 2) + rows_at(per_step, path_graph)  # [U, heads, T]
        return scores / math.sqrt(per_head)

    def _scores_per_node(
        self,
        query: torch.Tensor,
        key_nodes: torch.Tensor,
        key_steps: torch.Tensor,
        index: torch.Tensor,
        path_graph: torch.Tensor,
        node_graph: torch.Tensor,
    ) -> torch.Tensor:
        """`_scores` of every path [U, heads, T] from the scores of every (node, step) with its graph's
        query: rows 0..N-1 the nodes, row N + g graph g's zero node (a path's padding)."""
        n, b = key_nodes.shape[0] - 1, query.shape[0]
        rows = torch.cat([key_nodes[:n], key_nodes[n:].expand(b, -1)])  # [N + B, E]
        row_graph = torch.cat([node_graph, torch.arange(b, device=node_graph.device)])
        per_row = self._scores(rows_at(query, row_graph), rows.unsqueeze(1) + key_steps)  # [N + B, heads, T]
        row = torch.where(index < n, index, n + path_graph.unsqueeze(1))  # [U, T]
        return _at_steps(per_row.transpose(1, 2), row).transpose(1, 2).contiguous()

    def _context_split(
        self, weights: torch.Tensor, value_nodes: torch.Tensor, value_steps: torch.Tensor, index: torch.Tensor
    ) -> torch.Tensor:
        """Context [U, E] before the output map: each head's weights [U, heads, T] over the values of its
        path's nodes plus those over the steps' values (training's way: no [U, T, E] sum of the two)."""
        heads = self.attention.num_heads
        (u, t), per_head = index.shape, value_nodes.shape[1] // heads
        nodes = rows_at(value_nodes, index).view(u, t, heads, per_head)
        context = torch.einsum("uht,uthd->uhd", weights, nodes)
        context = context + torch.einsum("uht,thd->uhd", weights, value_steps.view(t, heads, per_head))
        return context.reshape(u, heads * per_head)

    @staticmethod
    def _weights(scores: torch.Tensor, padding: torch.Tensor) -> torch.Tensor:
        """Attention weights [U, heads, T] from scaled scores [U, heads, T]; padding: [U, T] bool."""
        return torch.softmax(scores.masked_fill(padding.unsqueeze(1), float("-inf")), dim=-1)

    def _project(self, context: torch.Tensor, weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(The output map of context [U, E], the weights [U, heads, T] averaged over heads [U, T])."""
        out = self.attention.out_proj
        return linear(context, out.weight, out.bias, exact=not self.training), weights.mean(1)


def _at_steps(table: torch.Tensor, row: torch.Tensor) -> torch.Tensor:
    """[U, T, C]: at path u's step t, `table[row[u, t], t]`. table: [R, T, C] per (row, step); row: [U, T]
    long (one `index_select` of the flattened table)."""
    t = table.shape[1]
    at = (row * t + torch.arange(t, device=row.device)).flatten()
    return table.reshape(-1, table.shape[2]).index_select(0, at).view(*row.shape, -1)


class LatentDecoder(nn.Module):
    def __init__(self, context: int, latent: int, hidden: int = 128, horizon: int = FUTURE_FRAMES) -> None:
        super().__init__()
        self.latent = latent
        self.horizon = horizon
        self.mlp = nn.Sequential(
            RowLinear(context + latent, hidden), nn.LeakyReLU(), RowLinear(hidden, horizon * 2)
        )

    def forward(
        self,
        context: torch.Tensor,
        path: torch.Tensor,
        z: torch.Tensor,
        per_path_offset: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """context: [U, C] one row per distinct path; path: [S] long, each sample's row of `context`; z:
        [S, latent] standard normal; per_path_offset [U, hidden]: added to the first layer's per-path part
        (None: nothing). Returns trajectories [S, 12, 2] (agent frame, metres).

        The first layer's product is split by its input: the context part once per path, the latent part
        once per sample (the same affine map as on the concatenation, a fraction of the work)."""
        first, activation, last = self.mlp
        exact = not self.training
        c = context.shape[1]
        per_path = linear(context, first.weight[:, :c], exact=exact)
        if per_path_offset is not None:
            per_path = per_path + per_path_offset
        per_sample = linear(z.to(context), first.weight[:, c:], first.bias, exact=exact)
        if torch.is_grad_enabled():
            hidden = activation(rows_at(per_path, path) + per_sample)
        else:  # the same numbers in one buffer ([S, 128]: 16 MB at batch 32) instead of three
            hidden = nn.functional.leaky_relu_(per_sample.add_(per_path[path]), activation.negative_slope)
        return last(hidden).view(-1, self.horizon, 2)
