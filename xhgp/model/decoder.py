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
    def __init__(self, focal: int, node: int, size: int, heads: int, max_steps: int) -> None:
        super().__init__()
        self.query = RowLinear(focal, size)
        self.key = RowLinear(node, size)
        self.value = RowLinear(node, size)
        self.attention = nn.MultiheadAttention(size, heads, batch_first=True)
        self.register_buffer("pe", positional_encoding(max_steps, node), persistent=False)

    def forward(
        self, focal: torch.Tensor, path_nodes: torch.Tensor, padding: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """focal: [U, F]; path_nodes: [U, T, C]; padding: [U, T] bool, True = no node (boolean mask, never a
        float one). Returns (context [U, size], weights [U, T])."""
        x = path_nodes + self.pe[: path_nodes.shape[1]]
        padding = padding.clone()
        empty = padding.all(1)
        padding[empty, 0] = False  # a path with no node attends to one zero vector instead of nothing
        return self._attend(self.query(focal), self.key(x), self.value(x), padding)

    def _attend(
        self, query: torch.Tensor, key: torch.Tensor, value: torch.Tensor, padding: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """`nn.MultiheadAttention` (its parameters) for one query per row, with row-exact products in eval
        mode. query: [U, E]; key, value: [U, T, E]; padding: [U, T] bool. Returns (context [U, E], weights
        [U, T] averaged over heads)."""
        mha, exact = self.attention, not self.training
        heads, size = mha.num_heads, mha.embed_dim
        per_head = size // heads
        w_q, w_k, w_v = mha.in_proj_weight.chunk(3)
        b_q, b_k, b_v = mha.in_proj_bias.chunk(3)
        u, t = key.shape[:2]
        q = linear(query, w_q, b_q, exact=exact).view(u, heads, 1, per_head)
        k = linear(key, w_k, b_k, exact=exact).view(u, t, heads, per_head).transpose(1, 2)
        v = linear(value, w_v, b_v, exact=exact).view(u, t, heads, per_head).transpose(1, 2)
        scores = (q * k).sum(-1) / math.sqrt(per_head)  # [U, heads, T]
        weights = torch.softmax(scores.masked_fill(padding.unsqueeze(1), float("-inf")), dim=-1)
        context = (weights.unsqueeze(-1) * v).sum(2).reshape(u, size)  # [U, E]
        context = linear(context, mha.out_proj.weight, mha.out_proj.bias, exact=exact)
        return context, weights.mean(1)


class LatentDecoder(nn.Module):
    def __init__(self, context: int, latent: int, hidden: int = 128, horizon: int = FUTURE_FRAMES) -> None:
        super().__init__()
        self.latent = latent
        self.horizon = horizon
        self.mlp = nn.Sequential(
            RowLinear(context + latent, hidden), nn.LeakyReLU(), RowLinear(hidden, horizon * 2)
        )

    def forward(self, context: torch.Tensor, path: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """context: [U, C] one row per distinct path; path: [S] long, each sample's row of `context`; z:
        [S, latent] standard normal. Returns trajectories [S, 12, 2] (agent frame, metres).

        The first layer's product is split by its input: the context part once per path, the latent part
        once per sample (the same affine map as on the concatenation, a fraction of the work)."""
        first, activation, last = self.mlp
        exact = not self.training
        c = context.shape[1]
        per_path = linear(context, first.weight[:, :c], exact=exact)
        per_sample = linear(z.to(context), first.weight[:, c:], first.bias, exact=exact)
        hidden = activation(per_path[path] + per_sample)
        return last(hidden).view(-1, self.horizon, 2)
