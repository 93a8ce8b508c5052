"""Horizontal-flip augmentation of batched heterographs (the agent frame mirrored about its +y axis)."""

from __future__ import annotations

import torch
from torch_geometric.data import HeteroData

from xhgp.graph_schema import AGENT_SHAPE, LANE, LANE_SHAPE, PEDESTRIAN, VEHICLE


def flip_horizontal(batch: HeteroData, probability: float, generator: torch.Generator) -> HeteroData:
    """Mirror each graph with `probability`: negate x, lane yaw and yaw rate, and the future's x. Returns a copy."""
    out = batch.clone()
    flip = torch.rand(int(out.num_graphs), generator=generator) < probability
    if not flip.any():
        return out
    lanes = out[LANE].x.view(-1, *LANE_SHAPE).clone()
    sel = flip[out[LANE].batch]
    lanes[sel, :, 0] *= -1  # x
    lanes[sel, :, 2] *= -1  # yaw (0 along +y, positive left)
    out[LANE].x = lanes.view(out[LANE].x.shape)
    for nt in (VEHICLE, PEDESTRIAN):
        seq = out[nt].x.view(-1, *AGENT_SHAPE).clone()
        sel = flip[out[nt].batch]
        seq[sel, :, 0] *= -1  # x
        seq[sel, :, 4] *= -1  # yaw rate
        out[nt].x = seq.view(out[nt].x.shape)
    y = out.y.clone()
    y[flip, :, 0] *= -1
    out.y = y
    return out
