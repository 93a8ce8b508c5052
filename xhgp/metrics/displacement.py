"""Displacement metrics with the devkit's definitions, on agent-frame tensors (fast, for validation).

Modes are ranked by probability; minADE_k / minFDE_k take the best of the top k; a top-k miss is when every
one of the top k modes has a point 2 m or more from the ground truth (`MissRateTopK`, tolerance 2).
The official numbers (`xhgp eval`) come from nuscenes-devkit's `compute_metrics` itself.
"""

from __future__ import annotations

import torch


def displacement_metrics(
    modes: torch.Tensor,
    probabilities: torch.Tensor,
    future: torch.Tensor,
    ks: tuple[int, ...] = (1, 5, 10),
    tolerance: float = 2.0,
) -> dict[str, torch.Tensor]:
    """modes [B, K, 12, 2], probabilities [B, K], future [B, 12, 2] -> per-sample metrics [B] by measure name
    (`minADE_k`, `minFDE_k`, `MissRate_k`: xhgp.metrics.measures)."""
    order = torch.argsort(probabilities, dim=1, descending=True)
    ranked = torch.gather(modes, 1, order[:, :, None, None].expand_as(modes))
    dist = (ranked - future[:, None]).norm(dim=-1)  # [B, K, 12]
    ade, fde, miss = dist.mean(-1), dist[..., -1], dist.max(-1).values >= tolerance
    out = {}
    for k in ks:
        k_ = min(k, modes.shape[1])
        out[f"minADE_{k}"] = ade[:, :k_].min(1).values
        out[f"minFDE_{k}"] = fde[:, :k_].min(1).values
        out[f"MissRate_{k}"] = miss[:, :k_].all(1).float()
    return out
