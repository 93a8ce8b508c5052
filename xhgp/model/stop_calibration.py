"""Calibrated stopping: how likely the focal car is to have stopped at the horizon on each sampled path, and
sample weights that give the stopping modes that probability.

The decoder is trained best-of-K (min-ADE), and k-means gives a mode the share of the samples it holds:
nothing in either is told how likely stopping is. A head on each distinct path's context, and on who is in
its way, predicts P(speed at 6 s < `STOPPED_MPS` | path); it is trained by the cross-entropy of the known
outcome on the path of the sample nearest the known future. Each path's samples are then re-weighted so
that its stopping ones carry that share of the path's mass: the traversal policy's probabilities of the
paths, the sampled trajectories and so every mode stay as they are; only the probabilities of the modes
change.
"""

from __future__ import annotations

import torch
from torch import nn

from xhgp.constants import FRAME_S, STOPPED_MPS
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.rowwise import RowLinear, sigmoid

LEADER_FEATURES = 5  # has a leader, its gap, its speed, is a pedestrian, the focal car's speed
GAP_SCALE_M = 80.0  # gaps beyond this read as no leader
SPEED_SCALE_MPS = 15.0


def speed_at_horizon(traj: torch.Tensor) -> torch.Tensor:
    """[...] m/s over the last 0.5 s step of trajectories [..., 12, 2] (m, any frame)."""
    return (traj[..., -1, :] - traj[..., -2, :]).norm(dim=-1) / FRAME_S


def leader_features(
    leaders: PathLeaders | None, focal_speed: torch.Tensor | None, paths: int
) -> torch.Tensor:
    """[U, LEADER_FEATURES] of each path's first agent in the way (zeros where the model has no geometry)."""
    if leaders is None or focal_speed is None:
        return torch.zeros(paths, LEADER_FEATURES)
    has = torch.isfinite(leaders.gap) & (leaders.gap < GAP_SCALE_M)
    gap = torch.where(has, leaders.gap, torch.full_like(leaders.gap, GAP_SCALE_M)) / GAP_SCALE_M
    speed = torch.where(has, leaders.speed, torch.zeros_like(leaders.speed)) / SPEED_SCALE_MPS
    pedestrian = (has & leaders.is_pedestrian).to(gap.dtype)
    return torch.stack([has.to(gap.dtype), gap, speed, pedestrian, focal_speed / SPEED_SCALE_MPS], 1)


class StopHead(nn.Module):
    """Logits [U] of P(stopped at 6 s) per distinct path, from its context [U, C] and its leader features
    (row-exact in eval mode, so a path's logit does not depend on its batch)."""

    def __init__(self, context: int, hidden: int = 64) -> None:
        super().__init__()
        self.net = nn.Sequential(
            RowLinear(context + LEADER_FEATURES, hidden), nn.ReLU(), RowLinear(hidden, 1)
        )

    def forward(self, contexts: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([contexts, features.to(contexts)], -1)).squeeze(-1)


def stop_weights(
    traj: torch.Tensor,
    sample_path: torch.Tensor,
    stop_logits: torch.Tensor,
    paths: int,
    through_logits: bool = False,
) -> torch.Tensor:
    """[B, S] weights of the sampled trajectories traj [B, S, 12, 2] (path of each: sample_path [B * S] into
    the U = `paths` distinct paths; stop_logits [U]) such that, per path, the stopping samples carry the
    head's probability of the path's samples and the moving ones the rest; a path whose samples all stop or
    all move keeps weight 1. The weights of a path sum to its sample count. `through_logits`: the weights
    carry the logits' gradient (a loss on the weighted prediction then trains the head), else none."""
    b, s = traj.shape[:2]
    stops = (speed_at_horizon(traj.detach()) < STOPPED_MPS).flatten().to(traj.dtype)  # [B * S]
    count = torch.zeros(paths, dtype=traj.dtype, device=traj.device).index_add_(
        0, sample_path, torch.ones_like(stops)
    )
    stopping = torch.zeros(paths, dtype=traj.dtype, device=traj.device).index_add_(0, sample_path, stops)
    share = stopping / count.clamp_min(1)  # of each path's samples that stop
    q = sigmoid((stop_logits if through_logits else stop_logits.detach()).to(traj.dtype))
    mixed = (share > 0) & (share < 1)
    up = torch.where(mixed, q / share.clamp_min(1e-12), torch.ones_like(q))
    down = torch.where(mixed, (1 - q) / (1 - share).clamp_min(1e-12), torch.ones_like(q))
    weights = torch.where(stops > 0, up[sample_path], down[sample_path])
    return weights.view(b, s)


def stop_loss(
    traj: torch.Tensor, sample_path: torch.Tensor, stop_logits: torch.Tensor, future: torch.Tensor
) -> torch.Tensor:
    """Binary cross-entropy of each graph's known outcome (future [B, 12, 2] slower than `STOPPED_MPS` at
    6 s) against the logit of the path of its sample nearest that future (ADE over traj [B, S, 12, 2]); mean
    over the batch."""
    b, s = traj.shape[:2]
    ade = (traj.detach() - future[:, None]).norm(dim=-1).mean(-1)  # [B, S]
    nearest = ade.argmin(1) + torch.arange(b, device=traj.device) * s
    logits = stop_logits[sample_path.to(traj.device)[nearest]]
    stopped = (speed_at_horizon(future) < STOPPED_MPS).to(logits.dtype)
    return nn.functional.binary_cross_entropy_with_logits(logits, stopped)
