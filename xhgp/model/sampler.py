"""Sampling lane-graph traversals from the policy with a seeded generator, de-duplicated with counts."""

from __future__ import annotations

import torch


def option_table(num_nodes: int, edges: torch.Tensor, edge_log_p: torch.Tensor, goal_log_p: torch.Tensor):
    """Per node, its options padded to the largest out-degree + 1: destinations [N, D+1] (-1 = goal) and
    probabilities [N, D+1] (0 for padding)."""
    src, dst = (
        edges.cpu()
    )  # the discrete sampling runs on the CPU with a CPU generator, whatever the model's device
    degree = (
        torch.bincount(src, minlength=num_nodes) if src.numel() else torch.zeros(num_nodes, dtype=torch.long)
    )
    width = int(degree.max()) + 1 if num_nodes else 1
    dest = torch.full((num_nodes, width), -2, dtype=torch.long)
    prob = torch.zeros(num_nodes, width)
    order = torch.argsort(src, stable=True)
    slot = torch.arange(src.numel()) - torch.repeat_interleave(torch.cumsum(degree, 0) - degree, degree)
    dest[src[order], slot] = dst[order]
    prob[src[order], slot] = edge_log_p.detach().cpu()[order].exp()
    dest[:, -1] = -1
    prob[:, -1] = goal_log_p.detach().cpu().exp()
    return dest, prob


def sample_traversals(init_mask: torch.Tensor, lane_batch: torch.Tensor, num_graphs: int, dest: torch.Tensor,
                      prob: torch.Tensor, samples: int, max_steps: int, generator: torch.Generator):  # fmt: skip
    """Sample `samples` traversals per graph. Returns sequences [B, S, max_steps] of node indices (-1 after
    the goal), and which graphs could start anywhere [B] (graphs without lane nodes cannot)."""
    init_mask, lane_batch = init_mask.cpu(), lane_batch.cpu()
    seq = torch.full((num_graphs, samples, max_steps), -1, dtype=torch.long)
    has_start = torch.zeros(num_graphs, dtype=torch.bool)
    for b in range(num_graphs):
        starts = torch.nonzero(init_mask & (lane_batch == b)).flatten()
        if starts.numel() == 0:
            starts = torch.nonzero(lane_batch == b).flatten()[:1]
        if starts.numel() == 0:
            continue
        has_start[b] = True
        current = starts[torch.randint(len(starts), (samples,), generator=generator)]
        alive = torch.ones(samples, dtype=torch.bool)
        for t in range(max_steps):
            seq[b, alive, t] = current[alive]
            choice = torch.multinomial(prob[current] + 1e-12, 1, generator=generator).squeeze(1)
            nxt = dest[current, choice]
            alive = alive & (nxt >= 0)
            current = torch.where(alive, nxt, current)
            if not alive.any():
                break
    return seq, has_start


def unique_traversals(seq: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Per graph: (unique sequences [U, T], counts [U], inverse [S] mapping each sample to its sequence)."""
    out = []
    for s in seq:
        uniq, inverse, counts = torch.unique(s, dim=0, return_inverse=True, return_counts=True)
        out.append((uniq, counts, inverse))
    return out
