"""The off-lane term of the training loss: sampled trajectories that leave the lanes.

Every sampled trajectory of the focal agent counts (as in Stay-on-Track, arXiv 2411.19747, which put a
drivable-area loss on all modes). A graph carries no drivable-area raster, but its lane nodes are the
centrelines of every lane and junction connector near the agent, as poses 1 m apart: a point farther than
`margin_m` from every lane pose is off the road. Every second pose is kept (2 m apart), so a point on a
3.2 m lane's edge is at most hypot(1.6, 1.0) = 1.9 m from a kept pose and the default margin of 2 m lets it
be. The term is that excess distance in metres, averaged over steps and samples and then over the batch's
graphs.

Cost: the distance from every sampled point to every lane pose is a [B, S x 12, P] block (32 graphs, 100
samples and about 500 kept poses: 19 M distances, the largest part of a training step), so the term
reads the first `SCORED_SAMPLES` samples of each graph only. The samples are drawn independently, so these
are a random subset and the term an unbiased estimate of the mean over all of them.

The reference lanes are the graph's lanes before perception augmentation: a lane node the augmentation hides
from the model is still road, so `road_reference` is taken from the batch after flipping and before
`augment_perception`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch_geometric.data import HeteroData
from torch_geometric.utils import to_dense_batch

from xhgp.graph_batch import node_graphs
from xhgp.graph_schema import LANE, LANE_SHAPE

DEFAULT_MARGIN_M = 2.0
POSE_STRIDE = 2  # every second lane pose (2 m apart)
SCORED_SAMPLES = 16  # sampled trajectories per graph the term reads
_CHUNK_POINTS = 4096  # sampled points per distance block (memory: chunk x lane poses floats)


@dataclass(frozen=True)
class RoadReference:
    """The lane poses of each graph of a batch: `points` [B, P, 2] metres, agent frame (padded), `valid` [B, P]."""

    points: torch.Tensor
    valid: torch.Tensor

    def to(self, device: torch.device | str) -> RoadReference:
        return RoadReference(self.points.to(device), self.valid.to(device))


def road_reference(batch: HeteroData) -> RoadReference:
    """The batch's lane poses (take it before perception augmentation removes lane nodes)."""
    store = batch[LANE]
    num_graphs = int(batch.num_graphs) if hasattr(batch, "num_graphs") else 1
    poses = store.x.view(-1, *LANE_SHAPE)[:, ::POSE_STRIDE, :2]  # [N, 10, 2]
    mask = store.mask.bool()[:, ::POSE_STRIDE]  # [N, 10]
    graph = node_graphs(store)
    point_graph = graph[:, None].expand_as(mask)[mask]
    points, valid = to_dense_batch(poses[mask], point_graph, batch_size=num_graphs)
    return RoadReference(points.detach(), valid)


def off_lane_distance(trajectories: torch.Tensor, road: RoadReference, margin_m: float) -> torch.Tensor:
    """Metres beyond `margin_m` from the nearest lane pose, [B, S, T], >= 0. trajectories [B, S, T, 2]
    agent frame. A graph without lanes gives 0 (nothing says where its road is)."""
    num_graphs, samples, steps, _ = trajectories.shape
    if road.points.shape[1] == 0:
        return trajectories.new_zeros(num_graphs, samples, steps)
    flat = trajectories.reshape(num_graphs, samples * steps, 2)
    far = torch.finfo(flat.dtype).max
    with torch.no_grad():  # which lane pose is nearest: no gradient through the choice
        nearest = torch.empty(num_graphs, samples * steps, dtype=torch.long, device=flat.device)
        for start in range(0, samples * steps, _CHUNK_POINTS):
            block = torch.cdist(flat[:, start : start + _CHUNK_POINTS].detach(), road.points)
            block = block.masked_fill(~road.valid[:, None, :], far)
            nearest[:, start : start + _CHUNK_POINTS] = block.argmin(dim=-1)
    target = torch.gather(road.points, 1, nearest[..., None].expand(-1, -1, 2))
    distance = (flat - target).norm(dim=-1)
    has_lanes = road.valid.any(dim=-1, keepdim=True).to(distance.dtype)
    excess = (distance - margin_m).clamp(min=0.0) * has_lanes
    return excess.view(num_graphs, samples, steps)


def off_lane_loss(
    trajectories: torch.Tensor,
    road: RoadReference,
    margin_m: float = DEFAULT_MARGIN_M,
    samples: int = SCORED_SAMPLES,
) -> torch.Tensor:
    """The batch's off-lane term (a scalar, metres): off_lane_distance of the first `samples` sampled
    trajectories of each graph, averaged over them and their steps, then over graphs."""
    return off_lane_distance(trajectories[:, :samples], road, margin_m).mean()
