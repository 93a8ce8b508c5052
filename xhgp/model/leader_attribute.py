"""The leader's nuScenes attribute in its predicted motion (`model.leader_sees_attribute`): a standing car
annotated `vehicle.parked` stays where one annotated `vehicle.stopped` (the head of a queue at a light)
drives off, and their 2 s of standing history cannot tell them apart (xhgp/data/agent_attributes.py).
"""

from __future__ import annotations

import torch
from torch import nn

from xhgp.data.agent_attributes import ATTRIBUTE_CODES
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.rowwise import RowLinear, zero_layer

LEADER_ATTRIBUTE_FEATURES = ATTRIBUTE_CODES + 1  # the attribute's one-hot code and the leader's speed


class LeaderAttribute(nn.Module):
    """What each leader's attribute changes of its predicted acceleration, added before `LeaderMotion`'s
    tanh, from the attribute (one-hot, `agent_attributes.attribute_code`) and the leader's speed along the
    path; starts at nought (the head as it was, bit for bit)."""

    def __init__(self, width: int = 16) -> None:
        super().__init__()
        self.mlp = nn.Sequential(
            RowLinear(LEADER_ATTRIBUTE_FEATURES, width), nn.LeakyReLU(), zero_layer(width, 1)
        )

    def forward(self, leaders: PathLeaders, attributes: torch.Tensor) -> torch.Tensor:
        """[U, L] the offset for the U paths' L leaders (`PathLeaders.each`' order; 0 where a path has no
        such leader); attributes [A] long: the code of each of the batch's vehicles then pedestrians, as
        the leaders' `agent` indexes them."""
        agent = leaders.stacked("agent")
        speed = leaders.stacked("speed")
        has = agent >= 0
        code = torch.where(has, attributes[agent.clamp(min=0)], torch.zeros_like(agent))
        one_hot = nn.functional.one_hot(code, ATTRIBUTE_CODES).to(speed.dtype)
        out = self.mlp(torch.cat([one_hot, (speed / 10.0).unsqueeze(-1)], -1)).squeeze(-1)
        return torch.where(has, out, torch.zeros_like(out))
