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
from xhgp.model.rowwise import RowLinear, padded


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
        ctx, w = padded(
            lambda q, k, v, m: self.attention(q, k, v, key_padding_mask=m),
            self.query(focal).unsqueeze(1),
            self.key(x),
            self.value(x),
            padding,
        )
        return ctx.squeeze(1), w.squeeze(1)


class LatentDecoder(nn.Module):
    def __init__(self, context: int, latent: int, hidden: int = 128, horizon: int = FUTURE_FRAMES) -> None:
        super().__init__()
        self.latent = latent
        self.horizon = horizon
        self.mlp = nn.Sequential(
            RowLinear(context + latent, hidden), nn.LeakyReLU(), RowLinear(hidden, horizon * 2)
        )

    def forward(self, context: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """context: [S, C] one row per sample; z: [S, latent] standard normal. Returns trajectories [S, 12, 2]
        (agent frame, metres)."""
        return self.mlp(torch.cat([context, z.to(context)], -1)).view(-1, self.horizon, 2)
