"""GRU encoders of sequences with validity masks: agent histories (5 frames) and lane nodes (20 poses).

A masked step leaves the hidden state unchanged, so right-aligned histories (observed frames last) and
left-aligned lane poses (padding last) are both encoded from their observed steps only.
"""

from __future__ import annotations

import torch
from torch import nn


class MaskedGRUEncoder(nn.Module):
    """Linear embedding, LeakyReLU, then a GRU over the valid steps.

    x: [N, T, F] float; mask: [N, T] bool. Returns [N, hidden].
    """

    def __init__(self, in_features: int, embed: int = 16, hidden: int = 32) -> None:
        super().__init__()
        self.embed = nn.Linear(in_features, embed)
        self.cell = nn.GRUCell(embed, hidden)
        self.hidden = hidden

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        h = x.new_zeros(x.shape[0], self.hidden)
        e = nn.functional.leaky_relu(self.embed(x))
        for t in range(x.shape[1]):
            step = self.cell(e[:, t], h)
            h = torch.where(mask[:, t : t + 1], step, h)
        return h
