"""Batched k-means in torch: the sampled trajectories of every agent of a batch clustered at once.

Replaces the reference's sklearn call per sample (dispatched through ray). Initialisation is k-means++ from
per-row uniforms (each agent's own random stream, see `streams.py`); at most `iterations` Lloyd steps; empty
clusters keep their previous centre. A row stops once its assignment no longer changes: the centres of an
unchanged assignment are the same numbers, so every later step would repeat it exactly; the steps go on
for the rows still moving only.

Every row is clustered on its own, with arithmetic that does not depend on the other rows: distances are
computed from differences (`cdist` without its matrix-product path) and cluster sums are sequential
`index_add`s, so an agent gets the same modes alone or in any batch.
"""

from __future__ import annotations

import torch

from xhgp.model.streams import categorical


def distances(x: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """x [B, S, F], centres [B, k, F] -> [B, S, k] Euclidean distances, each from its own differences."""
    return torch.cdist(x, centres, compute_mode="donot_use_mm_for_euclid_dist")


def cluster_sums(values: torch.Tensor, assign: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """values [B, S, D] summed per cluster of `assign` [B, S]: (sums [B, k, D], counts [B, k]).
    Differentiable in `values`."""
    b, s, d = values.shape
    index = (torch.arange(b, device=assign.device)[:, None] * k + assign).flatten()
    sums = values.new_zeros(b * k, d).index_add(0, index, values.reshape(b * s, d))
    counts = torch.bincount(index, minlength=b * k).to(values.dtype)
    return sums.view(b, k, d), counts.view(b, k)


def with_counts(x: torch.Tensor) -> torch.Tensor:
    """x [B, S, F] as the Lloyd steps sum it: [B * S, F + 1], each point's features and then a 1 (summed,
    the cluster's count)."""
    rows = x.reshape(-1, x.shape[-1])
    return torch.cat([rows, rows.new_ones(rows.shape[0], 1)], 1)


def cluster_means(
    points: torch.Tensor, assign: torch.Tensor, offsets: torch.Tensor, previous: torch.Tensor
) -> torch.Tensor:
    """A Lloyd step's centres [B, k, F]: the mean of each cluster's points, `previous` [B, k, F] for an empty
    cluster. points: `with_counts` of the B rows; assign: [B, S]; offsets: [B, 1] = arange(B) * k.

    The numbers of `cluster_sums`: each cluster's points added in point order (`index_add` along the points
    of the transposed view, where every point's F + 1 numbers lie together, which is faster than along
    the rows of [B * S, F]), the counts among them. Not differentiable."""
    b, k, f = previous.shape
    index = assign.flatten() if b == 1 else (offsets + assign).flatten()  # one row: offsets [[0]]
    sums = points.new_zeros(f + 1, b * k).index_add_(1, index, points.t())
    counts = sums[f]
    means = (sums[:f] / counts.clamp_min(1)).t().view(b, k, f)
    return torch.where((counts > 0).view(b, k, 1), means, previous)


def kmeans(
    points: torch.Tensor, k: int, iterations: int, u: torch.Tensor, stop_at_fixed_points: bool = True
) -> tuple[torch.Tensor, torch.Tensor]:
    """points: [B, S, F]; u: [B, k] uniforms in [0, 1) (row b: agent b's stream). Returns (assignment [B, S]
    in 0..k-1, centres [B, k, F]); k <= S. `stop_at_fixed_points=False` runs every step for every row (the
    same result, slower: what the early stop is tested against)."""
    b, s, _ = points.shape
    x = points.detach().cpu()  # the seeding is drawn on the CPU, whatever the device of the points
    u = u.cpu()
    rows = torch.arange(b)
    first = (u[:, 0] * s).long().clamp_max_(s - 1)
    centres = [x[rows, first]]
    nearest = distances(x, centres[0].unsqueeze(1)).squeeze(2)  # [B, S]
    for j in range(1, k):
        pick = categorical(nearest**2 + 1e-12, u[:, j], last=s - 1)  # every weight positive
        centres.append(x[rows, pick])
        nearest = torch.minimum(nearest, distances(x, centres[-1].unsqueeze(1)).squeeze(2))
    c = torch.stack(centres, 1)
    return _lloyd(x, c, iterations, points.device, stop_at_fixed_points)


def _lloyd(
    x: torch.Tensor, c: torch.Tensor, iterations: int, device: torch.device, stop: bool = True
) -> tuple[torch.Tensor, torch.Tensor]:
    """At most `iterations` Lloyd steps from centres c [B, k, F] on points x [B, S, F]; a row whose
    assignment did not change is at its fixed point and leaves the batch (its later steps would repeat it
    exactly), so the rows still moving are the only ones computed. Returns (assignment [B, S], centres)."""
    k = c.shape[1]
    offsets = torch.arange(x.shape[0])[:, None] * k
    assignment = torch.empty(x.shape[:2], dtype=torch.long)
    centres = c.clone()
    rows = torch.arange(x.shape[0])  # the rows still moving, in batch order
    summed = with_counts(x)
    previous = None
    for _ in range(iterations):
        assign = distances(x, c).argmin(-1)  # [A, S]
        if stop and previous is not None:
            if rows.numel() == 1:  # one row left: its fixed point is one comparison
                if torch.equal(assign, previous):
                    assignment[rows], centres[rows] = assign, c
                    return assignment.to(device), centres.to(device)
            else:
                settled = (assign == previous).all(1)
                if bool(settled.any()):
                    assignment[rows[settled]], centres[rows[settled]] = assign[settled], c[settled]
                    moving = ~settled
                    rows, x, c, assign = rows[moving], x[moving], c[moving], assign[moving]
                    if rows.numel() == 0:
                        return assignment.to(device), centres.to(device)
                    offsets, summed = offsets[: rows.numel()], with_counts(x)
        c = cluster_means(summed, assign, offsets, c)
        previous = assign
    assignment[rows], centres[rows] = distances(x, c).argmin(-1), c
    return assignment.to(device), centres.to(device)


def cluster_modes(
    traj: torch.Tensor,
    k: int,
    iterations: int,
    u: torch.Tensor,
    probabilities: str = "fraction",
    return_assignment: bool = False,
) -> tuple[torch.Tensor, ...]:
    """traj: [B, S, 12, 2] sampled trajectories; u: [B, k] uniforms for the seeding. Returns (modes
    [B, k, 12, 2] as cluster means of the full trajectories (differentiable), probabilities [B, k]) and, with
    `return_assignment`, each trajectory's mode [B, S]."""
    features = traj[:, :, [2, 5, 8, 11]].flatten(2)  # 1.5 s, 3 s, 4.5 s, 6 s
    assign, _ = kmeans(features, k, iterations, u)
    modes, probs = modes_of_assignment(traj, assign, k, probabilities)
    return (modes, probs, assign) if return_assignment else (modes, probs)


def modes_of_assignment(
    traj: torch.Tensor, assign: torch.Tensor, k: int, probabilities: str = "fraction"
) -> tuple[torch.Tensor, torch.Tensor]:
    """(modes [B, k, 12, 2], probabilities [B, k]) of trajectories [B, S, 12, 2] already assigned to modes."""
    b, s = traj.shape[:2]
    sums, counts = cluster_sums(traj.flatten(2), assign, k)
    modes = (sums / counts.clamp_min(1).unsqueeze(-1)).view(b, k, *traj.shape[2:])
    if probabilities == "rank":
        order = torch.argsort(counts, dim=1, descending=True, stable=True)
        ranks = torch.empty_like(order)
        ranks.scatter_(1, order, torch.arange(1, k + 1).expand(b, k))
        probs = 1.0 / ranks.to(traj.dtype)
        probs = probs / probs.sum(1, keepdim=True)
    else:
        probs = counts / s
    return modes, probs
