"""GNNExplainer (PyG's `torch_geometric.explain`) on the heterograph: one soft mask per relation, optimised so
that the masked graph keeps the target (a mode's trajectory, or a route's log-probability), with the
decoder held fixed (`FrozenSample`), the loss the trajectory distance (ADE) and PyG's size and entropy terms.

The restarts are a regularisation path: one copy of the graph per size coefficient of `EDGE_SIZES` (a
ladder from lenient to strict), optimised together in one batch (each copy has its own masks and its own
size term, so the copies do not interact), and the masks are averaged. An edge's importance is then about
the share of the ladder it survives: the edge that carries the effect keeps its mask under the strictest
coefficient, an edge that helps a little only under the lenient ones. A single coefficient leaves every edge
above it saturated near 1, and their order to the rounding of the CPU that trained the model
(docs/explanations.md). PyG's masks multiply the messages after the softmax, like `ObjectAttention`'s edge
weights. Afterwards every mask is removed from the model (its predictions are exactly what they were).
"""

from __future__ import annotations

import numpy as np
import torch
from torch_geometric.explain import Explainer, GNNExplainer
from torch_geometric.explain.algorithm.utils import clear_masks

from xhgp.explain.frozen import FrozenSample, Replicas
from xhgp.explain.targets import Target
from xhgp.graph_schema import EDGE_TYPES

EPOCHS = (
    50  # as good as 100 at lr 0.1 on the demo and the planted model (docs/explanations.md), half the time
)
LR = 0.1
EDGE_SIZES = (0.025, 0.05, 0.1, 0.2, 0.4)  # one copy each; x the sum of its mask, the loss in units of the
# no-message distance: see docs/explanations.md
EDGE_ENT = 1.0
ENTROPY_EPS = 1e-15


class TrajectoryGNNExplainer(GNNExplainer):
    """GNNExplainer whose regression loss is the trajectory distance (ADE) or the route log-probability gap,
    divided by `scale` (that distance when no message flows at all), so that a size coefficient means the
    same on every sample: under coefficient c an edge stays when it holds more than about c of the whole
    effect. Copy r of the batch has its own coefficient `edge_sizes[r]`; the entropy term is PyG's."""

    def __init__(self, target: Target, scale: float, edge_sizes: tuple[float, ...], **kwargs) -> None:
        super().__init__(**kwargs)
        self.target, self.scale = target, scale
        self.edge_sizes = torch.tensor(edge_sizes)

    def _loss_regression(self, y_hat: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self.target.distance(y_hat, y).sum() / self.scale

    def _apply_hetero_regularization(self, loss: torch.Tensor) -> torch.Tensor:
        """Size (per copy, its own coefficient) and entropy terms of every relation's masks [R * E_t], the
        copies replica-major as `Batch` lays them out."""
        copies = self.edge_sizes.numel()
        for edge_type, mask in self.edge_mask.items():
            hard = self.hard_edge_mask[edge_type]
            if mask is None or hard is None:
                continue  # the first epoch: PyG has not yet found which edges reach the output
            m = mask.sigmoid()
            size = (m * hard).view(copies, -1).sum(1)
            loss = loss + (self.edge_sizes * size).sum()
            kept = m[hard]
            entropy = -kept * torch.log(kept + ENTROPY_EPS) - (1 - kept) * torch.log(1 - kept + ENTROPY_EPS)
            loss = loss + self.coeffs["edge_ent"] * entropy.mean()
        return loss


class _Masked(torch.nn.Module):
    """The model as PyG's explainers call it: (x_dict, edge_index_dict) -> the target output of each copy."""

    def __init__(self, frozen: FrozenSample, target: Target, replicas: Replicas) -> None:
        super().__init__()
        self.frozen, self.target, self.replicas = frozen, target, replicas
        self.model = frozen.model  # PyG finds the MessagePassing modules to mask through this attribute

    def forward(self, x_dict: dict, edge_index_dict: dict) -> torch.Tensor:
        return self.target.evaluate(self.frozen, self.replicas)


def remove_masks(model: torch.nn.Module) -> None:
    """No mask left registered on the model (PyG leaves `_edge_mask` behind after some runs)."""
    clear_masks(model)
    for module in model.modules():
        for name in ("_edge_mask", "_loop_mask"):
            # a leftover Parameter key would cut later explainers' gradients
            module._parameters.pop(name, None)
            if hasattr(module, name):
                setattr(module, name, None)


def no_message_distance(frozen: FrozenSample, target: Target) -> float:
    """The target's distance from its full-graph value when every message is weighed 0 (at least 1e-3)."""
    one = target.replicate(frozen, 1)
    zeros = {et: torch.zeros(n) for et, n in frozen.edge_counts.items()}
    with torch.no_grad():
        full, empty = target.evaluate(frozen, one), target.evaluate(frozen, one, zeros)
    return max(float(target.distance(empty, full)[0]), 1e-3)


def gnn_explainer_edges(
    frozen: FrozenSample,
    target: Target,
    epochs: int = EPOCHS,
    lr: float = LR,
    edge_sizes: tuple[float, ...] = EDGE_SIZES,
    seed: int = 0,
) -> dict[tuple, np.ndarray]:
    """Mask values in [0, 1] per edge type (0 for edges the target does not depend on, and for those the
    model passes no message along), averaged over one copy per size coefficient, optimised together."""
    restarts = len(edge_sizes)
    replicas = target.replicate(frozen, restarts)
    batch = replicas.batch
    kept = frozen.model.messages_kept(batch)  # the edges the model passes messages along: those it masks
    edges = {
        et: batch[et].edge_index[:, kept[et]] if et in kept else batch[et].edge_index for et in EDGE_TYPES
    }
    edges = {et: ei for et, ei in edges.items() if ei.shape[1] > 0}
    x = {nt: batch[nt].x for nt in batch.node_types}
    was_training = frozen.model.training
    # PyG's Explainer ends by setting the wrapper's own mode on the model: give it the model's
    wrapper = _Masked(frozen, target, replicas).train(was_training)
    algorithm = TrajectoryGNNExplainer(
        target,
        no_message_distance(frozen, target),
        tuple(edge_sizes),
        epochs=epochs,
        lr=lr,
        edge_ent=EDGE_ENT,
    )
    explainer = Explainer(
        wrapper,
        algorithm,
        explanation_type="model",
        edge_mask_type="object",
        node_mask_type=None,
        model_config={"mode": "regression", "task_level": "graph", "return_type": "raw"},
    )
    try:
        with torch.random.fork_rng():  # PyG draws the initial masks from torch's global generator
            torch.manual_seed(seed)
            explanation = explainer(x, edges)
    finally:
        remove_masks(frozen.model)
        frozen.model.train(was_training)
    out = {}
    for et in EDGE_TYPES:
        n = frozen.graph[et].edge_index.shape[1]
        out[et] = np.zeros(n)
        if et in edges:
            mask = explanation[et].edge_mask.detach().cpu().numpy().reshape(restarts, -1)
            passing = kept[et][:n].cpu().numpy() if et in kept else slice(None)  # every copy keeps the same
            out[et][passing] = mask.mean(0)
    return out
