"""Three rules that keep vehicles' messages from encodings they cannot matter to; each a model switch, no weights.

`silence_vehicles_behind`:
The graph joins every vehicle to every lane node within 10 m (the paper's rule), so a car stopped 15 m
behind the focal car reaches the focal lane's encoding that the policy and the path attention read, and
through it the prediction (benchmarks/investigations/no_effect_changes.py --channels). A car behind cannot
be in the way of the focal car's next 6 s except by overtaking it, which the encoding of the focal car's own
past does not need it for. With the switch on, a vehicle whose last observed position lies more than
`BEHIND_FOCAL_M` behind the focal car's, along the focal car's heading (+y of the agent frame), sends no
vehicle-to-lane or vehicle-to-vehicle message; the graph itself keeps the paper's edges, so DSL edits and
explanations see the same graph, and the silenced edges report attention 0.

`vehicles_join_own_lanes`: the same graph's 10 m radius joins a car one lane over to the focal car's lane
nodes, so a car standing in the next lane changes the focal lane's encoding. With the switch a vehicle
other than the focal car sends its vehicle-to-lane messages only to the lane nodes with a pose within
`ON_LANE_M` of it: the lane it is on. The lanes beside still hear of it through the lane-to-lane edges, and
the focal car through vehicle-to-vehicle.

`silence_standing_vehicles_aside`: a car stopped one lane over still reaches the focal car's encoding, and
its leader's (which the decoder's leader-motion head reads), through vehicle-to-vehicle edges. With the
switch a vehicle standing (under `STANDING_MPS` at its last observed frame) on no lane node that the focal
car can drive onto without changing lanes - its start nodes and their successors - sends no
vehicle-to-vehicle message, so it changes no encoding that every path shares; on a path that does change
lanes towards it, or that its box reaches, the decoder's in-the-way search still finds it, and where it
waits in a queue of its own the lane it joins still carries that. A moving vehicle keeps its messages (it
may cut in), and so does a standing one on a reachable lane (a queue ahead, a car stopped on the road the
focal car turns into).
"""

from __future__ import annotations

import torch

from xhgp.graph_schema import AGENT_SHAPE, V2L, V2V
from xhgp.model.hetero_attention import EdgeType
from xhgp.model.in_the_way import last_observed_frame

BEHIND_FOCAL_M = 5.0  # a car's centre this far behind the focal car's has its front about at the focal's rear
STANDING_MPS = 0.5  # slower than this at its last observed frame, a vehicle stands
ON_LANE_M = 2.0  # a car on a 3.5 m lane is within 1.75 m of its centreline, 0.5 m of a pose along it
SILENCED_RELATIONS: tuple[EdgeType, ...] = (V2L, V2V)  # the relations whose source a silenced vehicle is


def last_frames(x: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(each agent's last observed frame [V, 5]: x, y m agent frame, speed m/s, acceleration, yaw rate;
    observed [V] bool) of histories x [V, 5 * 5] with mask [V, 5]."""
    h = x.view(-1, *AGENT_SHAPE)
    last = last_observed_frame(mask)
    return h[torch.arange(h.shape[0], device=h.device), last.clamp(min=0)], last >= 0


def vehicles_behind_focal(
    position: torch.Tensor, observed: torch.Tensor, graph: torch.Tensor, focal: torch.Tensor
) -> torch.Tensor:
    """[V] bool: the vehicles more than BEHIND_FOCAL_M behind their graph's focal car along its heading (agent
    frame, +y ahead). position [V, 2] m and observed [V] from `last_frames`, graph [V] each vehicle's graph,
    focal [B] the focal vehicles' indices. A vehicle never observed, and the focal car itself, is not behind."""
    ahead_m = position[:, 1]
    return observed & (ahead_m < ahead_m[focal][graph] - BEHIND_FOCAL_M)


def silenced_edges(
    edge_index: dict[EdgeType, torch.Tensor], behind: torch.Tensor
) -> dict[EdgeType, torch.Tensor]:
    """{relation: [E] bool, True for the edges kept} for the relations a vehicle behind loses its messages on
    (SILENCED_RELATIONS), given behind [V] bool."""
    return {et: ~behind[edge_index[et][0]] for et in SILENCED_RELATIONS if et in edge_index}


def on_own_lanes(
    edge_index: torch.Tensor,
    vehicle_position: torch.Tensor,
    lane_poses: torch.Tensor,
    lane_mask: torch.Tensor,
    focal: torch.Tensor,
) -> torch.Tensor:
    """[E] bool, True for the vehicle-to-lane edges `vehicles_join_own_lanes` keeps: the focal cars', and those
    whose vehicle lies within ON_LANE_M of one of the lane node's poses. edge_index [2, E] (vehicle, lane);
    vehicle_position [V, 2] m; lane_poses [N, 20, 2] m with lane_mask [N, 20]; focal [B] the focal vehicles'
    indices."""
    vehicle, lane = edge_index
    gap = (vehicle_position[vehicle].unsqueeze(1) - lane_poses[lane]).norm(dim=-1)  # [E, 20]
    nearest = gap.masked_fill(~lane_mask[lane], float("inf")).min(1).values
    return torch.isin(vehicle, focal) | (nearest <= ON_LANE_M)


def reachable_lanes(init: torch.Tensor, succ: torch.Tensor, hops: int) -> torch.Tensor:
    """[N] bool: the lane nodes a traversal can visit without changing lanes - the start nodes init [N] bool
    and every node within `hops` successor edges succ [2, E] of one (a batch of graphs at once: their edges
    do not cross)."""
    reach = init.clone()
    for _ in range(hops):
        grown = reach.clone()
        grown[succ[1][reach[succ[0]]]] = True
        if torch.equal(grown, reach):
            break
        reach = grown
    return reach


def vehicles_aside(
    v2l: torch.Tensor,
    on_lane: torch.Tensor,
    reachable: torch.Tensor,
    speed: torch.Tensor,
    observed: torch.Tensor,
    focal: torch.Tensor,
) -> torch.Tensor:
    """[V] bool: the vehicles standing (slower than STANDING_MPS at their last observed frame, speed [V] m/s)
    on no lane node the focal car can drive onto (reachable [N] of `reachable_lanes`): v2l [2, E] the
    vehicle-to-lane edges and on_lane [E] those whose vehicle is on the lane (`on_own_lanes`). A vehicle on no
    lane at all is aside; the focal car and a vehicle never observed are not."""
    on_route = torch.zeros(speed.shape[0], dtype=torch.bool, device=speed.device)
    on_route[v2l[0][on_lane & reachable[v2l[1]]]] = True
    aside = observed & (speed < STANDING_MPS) & ~on_route
    aside[focal] = False
    return aside
