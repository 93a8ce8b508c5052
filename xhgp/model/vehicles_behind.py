"""Which vehicles are behind the focal car, and the message edges they lose with `silence_vehicles_behind`.

The graph joins every vehicle to every lane node within 10 m (the paper's rule), so a car stopped 15 m
behind the focal car reaches the focal lane's encoding that the policy and the path attention read, and
through it the prediction (benchmarks/investigations/no_effect_changes.py --channels). A car behind cannot
be in the way of the focal car's next 6 s except by overtaking it, which the encoding of the focal car's own
past does not need it for. With the switch on, a vehicle whose last observed position lies more than
`BEHIND_FOCAL_M` behind the focal car's, along the focal car's heading (+y of the agent frame), sends no
vehicle-to-lane or vehicle-to-vehicle message; the graph itself keeps the paper's edges, so DSL edits and
explanations see the same graph, and the silenced edges report attention 0.
"""

from __future__ import annotations

import torch

from xhgp.graph_schema import AGENT_SHAPE, V2L, V2V
from xhgp.model.hetero_attention import EdgeType

BEHIND_FOCAL_M = 5.0  # a car's centre this far behind the focal car's has its front about at the focal's rear
SILENCED_RELATIONS: tuple[EdgeType, ...] = (V2L, V2V)  # the relations whose source a silenced vehicle is


def vehicles_behind_focal(
    x: torch.Tensor, mask: torch.Tensor, graph: torch.Tensor, focal: torch.Tensor
) -> torch.Tensor:
    """[V] bool: the vehicles more than BEHIND_FOCAL_M behind their graph's focal car along its heading (agent
    frame, +y ahead). x [V, 5 * 5] histories, mask [V, 5], graph [V] each vehicle's graph, focal [B] the focal
    vehicles' indices. A vehicle never observed, and the focal car itself, is not behind."""
    h = x.view(-1, *AGENT_SHAPE)
    order = torch.arange(mask.shape[1], device=mask.device)
    last = torch.where(mask, order, -1).max(1).values
    ahead_m = h[torch.arange(h.shape[0], device=h.device), last.clamp(min=0), 1]  # [V] y at the last frame
    focal_ahead_m = ahead_m[focal][graph]
    return (last >= 0) & (ahead_m < focal_ahead_m - BEHIND_FOCAL_M)


def silenced_edges(
    edge_index: dict[EdgeType, torch.Tensor], behind: torch.Tensor
) -> dict[EdgeType, torch.Tensor]:
    """{relation: [E] bool, True for the edges kept} for the relations a vehicle behind loses its messages on
    (SILENCED_RELATIONS), given behind [V] bool."""
    return {et: ~behind[edge_index[et][0]] for et in SILENCED_RELATIONS if et in edge_index}
