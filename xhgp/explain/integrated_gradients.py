"""Integrated Gradients (Captum, applied directly) over per-edge weights: an optimisation-free attribution.

The input is one weight per edge (all 1: the graph as it is), the baseline all 0 (no message at all), and
the output the distance of the target from its value on the baseline graph: ADE of the target mode, or the
gap in the route's log-probability. By completeness the attributions sum to that distance. PyG's
`CaptumExplainer` is not used: it puts heterogeneous masks through a sigmoid, which breaks completeness.
The integration steps are one batch of copies of the graph (`FrozenSample.forward(replicas=...)`).
"""

from __future__ import annotations

import numpy as np
import torch
from captum.attr import IntegratedGradients

from xhgp.explain.frozen import FrozenSample
from xhgp.explain.targets import Target
from xhgp.graph_schema import EDGE_TYPES

STEPS = 32


def integrated_gradients_edges(
    frozen: FrozenSample, target: Target, steps: int = STEPS
) -> tuple[dict[tuple, np.ndarray], dict]:
    """(attributions |IG| per edge type, {"completeness_gap": |sum(IG) - (F(1) - F(0))|, "delta": F(1) - F(0)})."""
    counts = [frozen.edge_counts[et] for et in EDGE_TYPES]
    total = sum(counts)
    if total == 0:
        return {et: np.zeros(0) for et in EDGE_TYPES}, {"completeness_gap": 0.0, "delta": 0.0}
    cache: dict[int, tuple] = {}

    def weights(w: torch.Tensor) -> dict:
        n = w.shape[0]
        parts = torch.split(w, counts, dim=1)
        return {et: p.reshape(n * c) for et, p, c in zip(EDGE_TYPES, parts, counts, strict=True) if c}

    def output(w: torch.Tensor) -> torch.Tensor:
        n = w.shape[0]
        if n not in cache:
            cache[n] = target.replicate(frozen, n)
        return target.evaluate(frozen, cache[n], weights(w))

    with torch.no_grad():
        baseline_out = output(torch.zeros(1, total))

    def forward(w: torch.Tensor) -> torch.Tensor:
        return target.distance(output(w), baseline_out.expand(w.shape[0], -1))

    ig = IntegratedGradients(forward)
    ones = torch.ones(1, total, requires_grad=True)
    attributions, delta = ig.attribute(
        ones,
        baselines=torch.zeros(1, total),
        n_steps=steps,
        internal_batch_size=steps,
        return_convergence_delta=True,
    )
    values = attributions.detach().abs()[0].numpy().astype(np.float64)
    with torch.no_grad():
        change = float(forward(torch.ones(1, total))[0])
    parts = np.split(values, np.cumsum(counts)[:-1])
    return dict(zip(EDGE_TYPES, parts, strict=True)), {
        "completeness_gap": float(abs(delta.item())),
        "delta": change,
    }
