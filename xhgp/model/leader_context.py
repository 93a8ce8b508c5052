"""What the yielding decoder's trajectory network sees of each path's first agent in the way
(`model.decoder_sees_leaders`).

The paper's decoder learns a path's speed from its attention context, where the car ahead is one input
among many: removing the leader changes that context little, and the mode stays as slow as the focal car's
history (docs/experiments/2026-12-24-the-decoder-sees-its-leader.md). Here the first agent in the way of
each path - whether there is one, its gap, speed, predicted acceleration, whether it is a pedestrian, with
the focal car's speed and offset from the path - enters the trajectory network's first layer directly, as
an offset of its per-path part from a layer that starts at nought (the decoder as it was, bit for bit).
With `model.decoder_sees_controls` a second such layer adds how far along the path the first stop line or
traffic light is (`ControlContext`): a car standing short of the line with nobody ahead moves up to it, one
at the line may be held by its light, which the map does not say.
"""

from __future__ import annotations

import torch
from torch import nn

from xhgp.model.car_following import LEADER_FEATURES, LEADER_MAX_ACCELERATION, leader_features
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.path_geometry import PathPolylines
from xhgp.model.rowwise import zero_layer

LEADER_CONTEXT_FEATURES = LEADER_FEATURES + 1  # `leader_features` and the leader's predicted acceleration
CONTROL_FEATURES = 2  # a stop line or light on the path within CONTROL_RANGE_M, its distance
CONTROL_RANGE_M = 100.0


def leader_context_features(
    leaders: PathLeaders, focal_speed: torch.Tensor, polylines: PathPolylines
) -> torch.Tensor:
    """[U, LEADER_CONTEXT_FEATURES] per path, about unit range: `leader_features` of its first agent in the
    way, then that agent's predicted acceleration / LEADER_MAX_ACCELERATION (0 where it is not predicted or
    there is no agent)."""
    features = leader_features(leaders, focal_speed, polylines.offset)
    acceleration = leaders.acceleration
    if acceleration is None:
        acceleration = torch.zeros_like(focal_speed)
    return torch.cat([features, (acceleration / LEADER_MAX_ACCELERATION).unsqueeze(1).to(features)], 1)


class LeaderContext(nn.Module):
    """[U, hidden]: the offset each path's leader features add to the trajectory network's first layer
    (row-exact in eval mode, so a path's offset does not depend on its batch); starts at nought."""

    def __init__(self, hidden: int) -> None:
        super().__init__()
        self.layer = zero_layer(LEADER_CONTEXT_FEATURES, hidden)

    def forward(
        self, leaders: PathLeaders, focal_speed: torch.Tensor, polylines: PathPolylines
    ) -> torch.Tensor:
        """leaders, focal_speed [U] m/s and polylines of the U paths."""
        return self.layer(leader_context_features(leaders, focal_speed, polylines))


def control_features(polylines: PathPolylines) -> torch.Tensor:
    """[U, CONTROL_FEATURES] per path: whether a stop line or traffic light lies ahead on it within
    CONTROL_RANGE_M, and its distance / 50 m (CONTROL_RANGE_M where there is none)."""
    gap = polylines.control_gap
    has = gap < CONTROL_RANGE_M
    distance = torch.where(has, gap.clamp(min=0.0), torch.full_like(gap, CONTROL_RANGE_M))
    return torch.stack([has.to(gap.dtype), distance / 50.0], 1)


class ControlContext(nn.Module):
    """[U, hidden]: the offset each path's first stop line or traffic light (`control_features`) adds to
    the trajectory network's first layer (row-exact in eval mode); starts at nought."""

    def __init__(self, hidden: int) -> None:
        super().__init__()
        self.layer = zero_layer(CONTROL_FEATURES, hidden)

    def forward(self, polylines: PathPolylines) -> torch.Tensor:
        """polylines of the U paths, with their `control_gap`."""
        return self.layer(control_features(polylines))
