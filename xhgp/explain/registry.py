"""The registry of explanation methods and `explain`, the one call that runs any of them.

GNNExplainer (PyG's explain package) and Integrated Gradients (Captum) are imported when first used: a run
that explains nothing does not pay for them."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict

from torch_geometric.data import HeteroData

from xhgp.data.scene import Scene
from xhgp.explain.attention import attention_edges, to_edge_importance
from xhgp.explain.explanation import Explanation, normalised
from xhgp.explain.frozen import FrozenSample
from xhgp.explain.targets import Target
from xhgp.graph import build_heterograph
from xhgp.model.xhgp import XHGP


def _attention(frozen: FrozenSample, target: Target, seed: int) -> tuple[dict, dict]:
    return attention_edges(frozen), {}


def _gnnexplainer(frozen: FrozenSample, target: Target, seed: int) -> tuple[dict, dict]:
    from xhgp.explain.gnn_explainer import gnn_explainer_edges

    return gnn_explainer_edges(frozen, target, seed=seed), {}


def _ig(frozen: FrozenSample, target: Target, seed: int) -> tuple[dict, dict]:
    from xhgp.explain.integrated_gradients import integrated_gradients_edges

    raw, details = integrated_gradients_edges(frozen, target)
    top = max((float(v.max()) for v in raw.values() if v.size), default=0.0)
    return {et: normalised(v, top) for et, v in raw.items()}, details


METHODS: dict[str, Callable[[FrozenSample, Target, int], tuple[dict, dict]]] = {
    "attention": _attention,
    "gnnexplainer": _gnnexplainer,
    "ig": _ig,
}


def explain_frozen(
    frozen: FrozenSample, method: str = "gnnexplainer", target: str = "best", seed: int = 0
) -> Explanation:
    """Explain a prepared `FrozenSample` (several methods and targets can share one)."""
    if method not in METHODS:
        raise ValueError(f"unknown explanation method {method!r}: {', '.join(METHODS)}")
    parsed = Target.parse(target, frozen)
    start = time.perf_counter()
    values, details = METHODS[method](frozen, parsed, seed)
    seconds = time.perf_counter() - start
    details = {"mode": int(parsed.mode), "probability": float(frozen.probabilities[parsed.mode]), **details}
    leaders = frozen.prediction.mode_leaders  # the car-following decoder's agent in the way of each mode
    if leaders:
        leader = leaders[parsed.mode]
        details["in_the_way"] = None if leader is None else asdict(leader)
    return Explanation(
        frozen.scene.token, method, target, to_edge_importance(frozen, values), seconds, details
    )


def explain(
    model: XHGP,
    scene: Scene,
    method: str = "gnnexplainer",
    target: str = "best",
    seed: int = 0,
    graph: HeteroData | None = None,
) -> Explanation:
    """Explain the prediction of one sample (its graph built from the Scene unless given) for `target`:
    `best` (the most probable mode), `mode:K` (the K-th most probable), `minade` (the mode closest to the
    recorded future) or `route` / `route:LANE` (the most sampled traversal's probability). `seed` is the run
    seed of the prediction being explained and of the method's own random draws."""
    frozen = FrozenSample.of(model, scene, graph if graph is not None else build_heterograph(scene), seed)
    return explain_frozen(frozen, method, target, seed)


__all__ = ["METHODS", "explain", "explain_frozen"]
