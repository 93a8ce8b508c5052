"""The leader-motion term of the training loss: each path's predicted leader acceleration held to the one
the leader's known future shows.

The leader-motion head (`car_following.LeaderMotion`) otherwise learns only through the focal agent's
trajectory: a queue's head that drives off and a car stopped for good look alike to it, and what it makes
of an inserted stopped car decides whether the IDM decoders stop behind it. Every training sample carries
its agents' futures (recorded ones, or re-simulated ones for counterfactual samples; `graph.with_agent_futures`),
so the head can be told directly. The realised acceleration of a leader is the constant one that, from its
speed along the path now (as the rollout starts it), covers the distance it travels from 0.5 s to 6 s:
a = 2 (d - v (6 - 0.5)) / (6^2 - 0.5^2), held within the head's range. Vehicles only (a pedestrian's walk
is mostly across the path, which its speed along the path does not describe); leaders whose future is
not known at every step are left out. A model that predicts how uncertain the acceleration is
(`leader_uncertainty`) is held to it by the Gaussian negative log-likelihood instead of the Huber loss.

`counterfactual_weight` weighs the leaders of counterfactual graphs (the batch's graph-level
`counterfactual` flag) against the recorded ones': the recorded traffic holds few standing cars with
nothing ahead of them that stay standing (a queue's head drives off), the re-simulated edits hold many, and
the loss is their weighted mean.
"""

from __future__ import annotations

import torch
from torch_geometric.data import HeteroData

from xhgp.constants import FRAME_S, FUTURE_FRAMES
from xhgp.graph_batch import node_graphs
from xhgp.graph_schema import PEDESTRIAN, VEHICLE
from xhgp.model.car_following import LEADER_MAX_ACCELERATION
from xhgp.model.in_the_way import PathLeaders

HUBER_DELTA_MPS2 = 1.0


def realised_acceleration(future: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """[R] m/s^2: the constant acceleration from `speed` [R] m/s that covers the distance along `future`
    [R, 12, 2] m (its points at 0.5 s ... 6 s) from its first point to its last, within
    +-LEADER_MAX_ACCELERATION."""
    return constant_acceleration((future[:, 1:] - future[:, :-1]).norm(dim=-1).sum(1), speed)


def constant_acceleration(travelled: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """[R] m/s^2: the constant acceleration from `speed` [R] m/s that covers `travelled` [R] m between the
    future's first step (0.5 s) and its last (6 s), within +-LEADER_MAX_ACCELERATION."""
    first, last = FRAME_S, FUTURE_FRAMES * FRAME_S
    acceleration = 2.0 * (travelled - speed * (last - first)) / (last**2 - first**2)
    return acceleration.clamp(-LEADER_MAX_ACCELERATION, LEADER_MAX_ACCELERATION)


def leader_motion_loss(
    leaders: PathLeaders | None, batch: HeteroData, counterfactual_weight: float = 1.0
) -> torch.Tensor:
    """The Huber loss (m/s^2) of each path's predicted vehicle-leader acceleration against its realised one
    (or its negative log-likelihood under the predicted `acceleration_std`), mean over the paths' leaders
    (`PathLeaders.each`: first, binding, queue's end) whose future is known, a counterfactual graph's
    leaders weighing `counterfactual_weight` each and the others 1; 0 when there is none, or no prediction
    (`leaders.acceleration` None). Agent futures: the batch's vehicle then pedestrian nodes' `future`
    [N, 12, 2] (NaN where unknown), as `leaders.agent` indexes them."""
    device = batch.y.device
    if leaders is None or leaders.acceleration is None or "future" not in batch[VEHICLE]:
        return torch.zeros((), device=device)
    futures = torch.cat([batch[VEHICLE].future, batch[PEDESTRIAN].future])
    weights = _agent_weights(batch, counterfactual_weight).to(device)
    total, weight = torch.zeros((), device=device), torch.zeros((), device=device)
    for chosen in leaders.each():
        agent = chosen.agent.clamp(min=0)
        future = futures[agent]
        known = (chosen.agent >= 0) & ~chosen.is_pedestrian & torch.isfinite(future).all(-1).all(-1)
        if not known.any():
            continue
        target = realised_acceleration(future[known], chosen.speed[known].detach())
        if chosen.acceleration_std is None:
            loss = torch.nn.functional.huber_loss(
                chosen.acceleration[known], target, reduction="none", delta=HUBER_DELTA_MPS2
            )
        else:  # the Gaussian negative log-likelihood, its constant left out
            std = chosen.acceleration_std[known]
            loss = 0.5 * ((chosen.acceleration[known] - target) / std) ** 2 + torch.log(std)
        each = weights[agent[known]].to(loss.dtype)
        total, weight = total + (each * loss).sum(), weight + each.sum()
    return total / weight if weight > 0 else total


def _agent_weights(batch: HeteroData, counterfactual_weight: float) -> torch.Tensor:
    """[N] each vehicle then pedestrian node's weight: `counterfactual_weight` in a graph flagged
    `counterfactual`, 1 elsewhere (every node 1 when the batch carries no flag)."""
    nodes = batch[VEHICLE].future.shape[0] + batch[PEDESTRIAN].future.shape[0]
    if counterfactual_weight == 1.0 or "counterfactual" not in batch:
        return torch.ones(nodes)
    graph = torch.cat([node_graphs(batch[VEHICLE]), node_graphs(batch[PEDESTRIAN])])
    flagged = batch.counterfactual.flatten().bool()[graph]
    return torch.where(flagged, torch.tensor(float(counterfactual_weight)), torch.tensor(1.0))
