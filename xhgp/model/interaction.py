"""The interaction term of the training loss: sampled trajectories that drive into another agent's box.

Every sampled trajectory of the focal agent counts, not only the mode nearest the recorded future. For each
other agent whose future is known at a step (counterfactual training samples carry the re-simulated one; a
stopped agent stays put), the focal box centre is compared with the agent's box at the same step, inflated
by half the focal box (the two boxes taken as aligned): the penetration depth, min(half length - |along|,
half width - |across|) clamped at 0, in metres. The term is the depth summed over agents, averaged over
steps and samples, and averaged over the batch's graphs (graphs without known futures add 0).
"""

from __future__ import annotations

import torch
from torch_geometric.data import HeteroData

from xhgp.graph_batch import node_graphs
from xhgp.graph_schema import FOCAL_INDEX, PEDESTRIAN, VEHICLE


def box_penetration(
    points: torch.Tensor, centre: torch.Tensor, heading: torch.Tensor, half_extent: torch.Tensor
) -> torch.Tensor:
    """Depth (m, >= 0) of `points` [..., 2] inside boxes at `centre` [..., 2] with `heading` [...] (radians,
    0 along +y) and `half_extent` [..., 2] (half width, half length); 0 outside."""
    d = points - centre
    along = -d[..., 0] * torch.sin(heading) + d[..., 1] * torch.cos(heading)
    across = d[..., 0] * torch.cos(heading) + d[..., 1] * torch.sin(heading)
    depth = torch.minimum(half_extent[..., 1] - along.abs(), half_extent[..., 0] - across.abs())
    return depth.clamp(min=0.0)


def interaction_loss(trajectories: torch.Tensor, batch: HeteroData) -> torch.Tensor:
    """The batch's interaction term (a scalar, metres). trajectories [B, S, 12, 2] agent frame; the batch's
    vehicle and pedestrian nodes carry `future` [N, 12, 2] (NaN where unknown), `future_heading` [N, 12] and
    `box` [N, 2] (graph.with_agent_futures)."""
    num_graphs = trajectories.shape[0]
    total = trajectories.new_zeros(num_graphs)
    if "future" not in batch[VEHICLE]:
        return total.mean()
    ptr = batch[VEHICLE].ptr if "ptr" in batch[VEHICLE] else torch.tensor([0, batch[VEHICLE].num_nodes])
    focal_box = batch[VEHICLE].box[ptr[:-1] + FOCAL_INDEX]  # [B, 2]
    for node_type in (VEHICLE, PEDESTRIAN):
        store = batch[node_type]
        if store.num_nodes == 0:
            continue
        graph = node_graphs(store)
        known = torch.isfinite(store.future).all(-1)  # [N, 12]
        if node_type == VEHICLE:
            known[ptr[:-1] + FOCAL_INDEX] = False
        rows = torch.nonzero(known.any(-1)).flatten()
        if len(rows) == 0:
            continue
        g = graph[rows]
        centre = torch.nan_to_num(store.future[rows])[:, None]  # [R, 1, 12, 2]
        half = ((store.box[rows] + focal_box[g]) / 2)[:, None, None]  # [R, 1, 1, 2]
        depth = box_penetration(trajectories[g], centre, store.future_heading[rows][:, None], half)
        depth = depth * known[rows][:, None].to(depth.dtype)  # [R, S, 12]
        total = total.index_add(0, g, depth.mean(dim=(1, 2)))
    return total.mean()
