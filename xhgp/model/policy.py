"""The lane-graph traversal policy (PGP's): at each lane node, a distribution over its outgoing succ / prox
edges and a "goal" option (stop here).

Edge scores come from [focal || source node || destination node || one-hot edge type], goal scores from
[focal || node]; both through small MLPs; log-probabilities are normalised per source node over its edges and
its goal. The behaviour-cloning loss is -sum log pi over the recorded traversal's edges and goal.
"""

from __future__ import annotations

import torch
from torch import nn

from xhgp.model.groups import group_softmax
from xhgp.model.rowwise import RowLinear


def _mlp(i: int, h: int) -> nn.Sequential:
    return nn.Sequential(RowLinear(i, h), nn.LeakyReLU(), RowLinear(h, h), nn.LeakyReLU(), RowLinear(h, 1))


class TraversalPolicy(nn.Module):
    def __init__(self, focal: int, node: int, hidden: int = 32) -> None:
        super().__init__()
        self.edge_mlp = _mlp(focal + 2 * node + 2, hidden)
        self.goal_mlp = _mlp(focal + node, hidden)

    def forward(
        self, focal_per_node: torch.Tensor, nodes: torch.Tensor, edges: torch.Tensor, edge_type: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """focal_per_node: [N, F] the focal encoding of each node's graph; nodes: [N, C]; edges: [2, E]
        (succ and prox); edge_type: [E] 0 = succ, 1 = prox. Returns (edge log-prob [E], goal log-prob [N])."""
        src, dst = edges
        one_hot = nn.functional.one_hot(edge_type, 2).float()
        edge_score = self.edge_mlp(
            torch.cat([focal_per_node[src], nodes[src], nodes[dst], one_hot], -1)
        ).squeeze(-1)
        goal_score = self.goal_mlp(torch.cat([focal_per_node, nodes], -1)).squeeze(-1)
        n = nodes.shape[0]
        index = torch.cat([src, torch.arange(n, device=nodes.device)])
        log_p = torch.log(group_softmax(torch.cat([edge_score, goal_score]), index, n).clamp_min(1e-12))
        return log_p[: src.shape[0]], log_p[src.shape[0] :]


def behaviour_cloning_loss(
    edge_log_p: torch.Tensor,
    goal_log_p: torch.Tensor,
    visited: torch.Tensor,
    goal: torch.Tensor,
    num_graphs: int,
) -> torch.Tensor:
    """-sum log pi of the walked edges and the goal nodes, per graph (mean over the batch)."""
    return -(edge_log_p[visited].sum() + goal_log_p[goal].sum()) / max(num_graphs, 1)
