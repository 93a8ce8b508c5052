"""Batched k-means in torch: the sampled trajectories of every agent of a batch clustered at once.

Replaces the reference's sklearn call per sample (dispatched through ray). Initialisation is k-means++ with a
seeded generator; `iterations` Lloyd steps; empty clusters keep their previous centre.
"""

from __future__ import annotations

import torch


def kmeans(
    points: torch.Tensor, k: int, iterations: int, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """points: [B, S, F]. Returns (assignment [B, S] in 0..k-1, centres [B, k, F]); k <= S."""
    b, s, _ = points.shape
    x = points.detach().cpu()  # seeded with a CPU generator, whatever the device of the points
    first = torch.randint(s, (b,), generator=generator)
    centres = [x[torch.arange(b), first]]
    for _ in range(1, k):
        d = torch.cdist(x, torch.stack(centres, 1)).min(-1).values ** 2  # [B, S]
        weights = d + 1e-12
        pick = torch.multinomial(weights / weights.sum(1, keepdim=True), 1, generator=generator).squeeze(1)
        centres.append(x[torch.arange(b), pick])
    c = torch.stack(centres, 1)
    for _ in range(iterations):
        assign = torch.cdist(x, c).argmin(-1)  # [B, S]
        one_hot = torch.nn.functional.one_hot(assign, k).to(x.dtype)  # [B, S, k]
        counts = one_hot.sum(1)  # [B, k]
        sums = torch.einsum("bsk,bsf->bkf", one_hot, x)
        c = torch.where(counts.unsqueeze(-1) > 0, sums / counts.clamp_min(1).unsqueeze(-1), c)
    return torch.cdist(x, c).argmin(-1).to(points.device), c.to(points.device)


def cluster_modes(
    traj: torch.Tensor, k: int, iterations: int, generator: torch.Generator, probabilities: str = "fraction"
):
    """traj: [B, S, 12, 2] sampled trajectories. Returns (modes [B, k, 12, 2] as cluster means of the full
    trajectories (differentiable), probabilities [B, k])."""
    b, s = traj.shape[:2]
    features = traj[:, :, [2, 5, 8, 11]].flatten(2)  # 1.5 s, 3 s, 4.5 s, 6 s
    assign, _ = kmeans(features, k, iterations, generator)
    one_hot = torch.nn.functional.one_hot(assign, k).to(traj.dtype)  # [B, S, k]
    counts = one_hot.sum(1)  # [B, k]
    modes = torch.einsum("bsk,bstd->bktd", one_hot, traj) / counts.clamp_min(1)[:, :, None, None]
    if probabilities == "rank":
        order = torch.argsort(counts, dim=1, descending=True)
        ranks = torch.empty_like(order)
        ranks.scatter_(1, order, torch.arange(1, k + 1).expand(b, k))
        probs = 1.0 / ranks.to(traj.dtype)
        probs = probs / probs.sum(1, keepdim=True)
    else:
        probs = counts / s
    return modes, probs
