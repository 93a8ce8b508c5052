"""The contract the explanations rely on: PyG's GNNExplainer can mask every relation's messages."""

from __future__ import annotations

import torch
from torch_geometric.explain import Explainer, GNNExplainer

from tests import scene_builders as sb
from xhgp.data.nuscenes import DEFAULT_SETTINGS
from xhgp.data.traversal import ground_truth_traversal
from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP


class ModesOf(torch.nn.Module):
    """`model(x_dict, edge_index_dict)` -> the K modes, drawing the same random numbers on every call."""

    def __init__(self, model: XHGP, graph, seed: int = 0) -> None:
        super().__init__()
        self.model, self.graph, self.seed = model, graph, seed

    def forward(self, x_dict, edge_index_dict):
        g = self.graph.clone()
        for nt, x in x_dict.items():
            g[nt].x = x
        for et in EDGE_TYPES:
            g[et].edge_index = edge_index_dict.get(et, torch.zeros(2, 0, dtype=torch.long))
        return self.model(g, torch.Generator().manual_seed(self.seed), samples=30).modes.flatten(1)


def test_gnn_explainer_masks_every_relation_of_the_heterograph():
    torch.manual_seed(0)
    base = sb.scene(
        sb.t_junction().lanes,
        [
            sb.agent("a", 3, 10, speed=4),
            sb.agent("b", -2, 15),
            sb.agent("p", -3, 5, "human.pedestrian.adult"),
        ],
    )
    scene = sb.scene(
        base.lanes,
        base.agents,
        base.focal,
        ground_truth_traversal(base.lanes, base.focal.future, DEFAULT_SETTINGS.extent),
    )
    graph = build_heterograph(scene)
    x = {nt: graph[nt].x for nt in ("lane", "vehicle", "pedestrian")}
    edges = {
        et: graph[et].edge_index for et in EDGE_TYPES if graph[et].edge_index.shape[1] > 0
    }  # empty types crash PyG
    explainer = Explainer(
        ModesOf(XHGP(ModelConfig()).eval(), graph),
        GNNExplainer(epochs=10),
        explanation_type="model",
        edge_mask_type="object",
        model_config={"mode": "regression", "task_level": "graph", "return_type": "raw"},
    )
    explanation = explainer(x, edges)
    assert set(explanation.edge_mask_dict) == set(edges)
    for et, mask in explanation.edge_mask_dict.items():
        assert mask.shape == (edges[et].shape[1],) and torch.isfinite(mask).all()
    # the masks reach the model: removing a relation's edges changes the modes (so its mask has a gradient)
    wrapped = ModesOf(explainer.model.model, graph)
    with torch.no_grad():
        full = wrapped(x, edges)
        for et in edges:
            assert not torch.allclose(wrapped(x, {k: v for k, v in edges.items() if k != et}), full), et
