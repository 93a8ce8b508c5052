"""The yielding decoder (`model.decoder: yielding`): the paper's decoder, each trajectory then slowed along
itself by what the agent in the way of its path costs an IDM driver.

For each sample, the paper's latent decoder gives a trajectory; a small MLP of (its path's context and
leader features, its latent z) gives IDM's parameters (`car_following.IDM_RANGES`); two rollouts from the
focal car's speed - one behind the path's leader (`in_the_way.py`), one on a free road - give the distance
the leader costs at each step, `lost = free - behind >= 0` [S, 12] m; each trajectory point is moved back
along the trajectory's own polyline by that distance (never backwards in time). With no agent in the way the
two rollouts are the same numbers, `lost` is exactly 0 and the trajectory is the paper decoder's, bit for
bit: the decoder starts from a checkpoint of the paper's decoder (`decoder.mlp.*`), only `decoder.idm.*` new.

Why: the paper's decoder slows for a car ahead only as far as its attention context says so; here the
slowing for the first agent in the way is structural - a stopped car 30 m ahead of a car at 13 m/s brakes
it to a stop behind the car - and an edit that puts nobody in the way changes nothing.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from xhgp.constants import FUTURE_FRAMES
from xhgp.model.car_following import IDM_RANGES, LEADER_FEATURES, idm_rollout, leader_features
from xhgp.model.decoder import LatentDecoder
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.path_geometry import PathPolylines
from xhgp.model.rowwise import RowLinear, linear

IDM_HIDDEN = 64


def slowed_along(traj: torch.Tensor, lost: torch.Tensor) -> torch.Tensor:
    """Trajectories [S, T, 2] (m, agent frame, starting from the origin) with each point moved back along the
    trajectory's own polyline by `lost` [S, T] m (>= 0; clamped at the start, never moving back in time).
    Points with lost == 0 are returned as they are."""
    s, t, _ = traj.shape
    points = torch.cat([traj.new_zeros(s, 1, 2), traj], 1)  # [S, T + 1, 2]
    segment = points[:, 1:] - points[:, :-1]  # [S, T, 2]
    length = torch.sqrt((segment * segment).sum(-1) + 1e-12)  # no infinite gradient for a stopped step
    arc = torch.cat([traj.new_zeros(s, 1), length.cumsum(1)], 1)  # [S, T + 1]
    target = torch.cummax((arc[:, 1:] - lost).clamp(min=0.0), 1).values  # [S, T]
    index = torch.searchsorted(arc.detach().contiguous(), target.detach().contiguous(), right=True) - 1
    index = index.clamp(0, t - 1)
    start = arc.gather(1, index)
    frac = ((target - start) / length.gather(1, index)).clamp(0.0, 1.0).unsqueeze(-1)
    at = index.unsqueeze(-1).expand(-1, -1, 2)
    moved = points.gather(1, at) + frac * segment.gather(1, at)
    return torch.where((lost > 0).unsqueeze(-1), moved, traj)


class YieldingDecoder(LatentDecoder):
    """The paper's decoder (its `mlp`), slowed for the agent in the way of each path (`idm`)."""

    def __init__(self, context: int, latent: int, hidden: int = 128, horizon: int = FUTURE_FRAMES) -> None:
        super().__init__(context, latent, hidden, horizon)
        self.idm = nn.Sequential(
            RowLinear(context + LEADER_FEATURES + latent, IDM_HIDDEN),
            nn.LeakyReLU(),
            RowLinear(IDM_HIDDEN, len(IDM_RANGES)),
        )
        last = self.idm[2]
        with torch.no_grad():
            last.weight.mul_(0.1)
            for i, (low, high, initial) in enumerate(IDM_RANGES.values()):
                x = (initial - low) / (high - low)
                last.bias[i] = math.log(x / (1 - x))

    def forward(
        self,
        context: torch.Tensor,
        path: torch.Tensor,
        z: torch.Tensor,
        polylines: PathPolylines,
        leaders: PathLeaders,
        focal_speed: torch.Tensor,
    ) -> torch.Tensor:
        """context: [U, C] one row per distinct path; path: [S] long, each sample's path row; z: [S, latent];
        polylines and leaders of the U paths; focal_speed [U] m/s. Returns trajectories [S, 12, 2] (agent
        frame, metres)."""
        traj = super().forward(context, path, z)
        lost = self.lost_distance(context, path, z, polylines, leaders, focal_speed)
        return slowed_along(traj, lost)

    def lost_distance(
        self,
        context: torch.Tensor,
        path: torch.Tensor,
        z: torch.Tensor,
        polylines: PathPolylines,
        leaders: PathLeaders,
        focal_speed: torch.Tensor,
    ) -> torch.Tensor:
        """[S, 12] m: how much less an IDM driver covers behind the path's leader than on a free road."""
        first, activation, last = self.idm
        exact = not self.training
        per_path_input = torch.cat(
            [context, leader_features(leaders, focal_speed, polylines.offset).to(context)], -1
        )
        c = per_path_input.shape[1]
        per_path = linear(per_path_input, first.weight[:, :c], exact=exact)
        per_sample = linear(z.to(context), first.weight[:, c:], first.bias, exact=exact)
        raw = last(activation(per_path[path] + per_sample))
        params = {
            name: low + (high - low) * torch.sigmoid(raw[:, i])
            for i, (name, (low, high, _)) in enumerate(IDM_RANGES.items())
        }
        speed, gap = focal_speed[path], leaders.gap[path]
        behind, _ = idm_rollout(speed, gap, leaders.speed[path], params, self.horizon)
        free, _ = idm_rollout(
            speed, torch.full_like(gap, math.inf), torch.zeros_like(gap), params, self.horizon
        )
        return (free - behind).clamp(min=0.0)
