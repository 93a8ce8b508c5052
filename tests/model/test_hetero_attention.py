"""The heterogeneous attention layer computes the same numbers with all relations at once (eval mode, what
inference runs) as one PyG `propagate` per relation (what training and the explainers run)."""

from __future__ import annotations

import pytest
import torch
from torch_geometric.data import Batch

from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES, LANE, PEDESTRIAN, VEHICLE
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


@pytest.fixture(scope="module")
def layer_inputs(demo_scenes):
    model = load_checkpoint(SHIPPED_CHECKPOINT)[0].eval()
    batches = [build_heterograph(demo_scenes[0])], [build_heterograph(s) for s in demo_scenes[:9]]
    inputs = []
    with torch.no_grad():
        for graphs in batches:
            batch = Batch.from_data_list(graphs)
            x = {nt: batch[nt].x for nt in (LANE, VEHICLE, PEDESTRIAN)}
            masks = {nt: batch[nt].mask for nt in x}
            focal = batch[VEHICLE].ptr[:-1]
            enc, _ = model.encode_nodes(x, masks, focal)
            inputs.append((enc, {et: batch[et].edge_index for et in EDGE_TYPES}))
    return model.layers, inputs


def _same(a: tuple, b: tuple) -> None:
    (x_a, att_a), (x_b, att_b) = a, b
    assert x_a.keys() == x_b.keys()
    for nt in x_a:
        assert torch.equal(x_a[nt], x_b[nt]), nt
    for et in EDGE_TYPES:
        assert torch.equal(att_a["object"][et], att_b["object"][et]), et
    for nt in att_a["type"]:
        assert torch.equal(att_a["type"][nt], att_b["type"][nt]), nt


def test_all_relations_at_once_equals_one_propagate_per_relation(layer_inputs):
    layers, inputs = layer_inputs
    with torch.no_grad():
        for enc, edge_index in inputs:
            for layer in layers:
                fused = layer(enc, edge_index)
                _same(fused, layer._per_relation(enc, edge_index, None))
                enc = fused[0]


def test_edges_removed_and_relations_without_edges(layer_inputs):
    layers, inputs = layer_inputs
    enc, edge_index = inputs[1]
    thinned = {et: ei[:, ::3] for et, ei in edge_index.items()}
    thinned[EDGE_TYPES[2]] = edge_index[EDGE_TYPES[2]][:, :0]  # no v2l edge at all
    with torch.no_grad():
        _same(layers[0](enc, thinned), layers[0]._per_relation(enc, thinned, None))
        assert layers[0](enc, thinned)[1]["object"][EDGE_TYPES[2]].shape == (0,)


def test_explanations_and_training_take_the_per_relation_path(layer_inputs):
    layers, inputs = layer_inputs
    enc, edge_index = inputs[0]
    layer = layers[0]
    weights = {et: torch.ones(ei.shape[1]) for et, ei in edge_index.items()}
    calls = []
    module = next(iter(layer.relations.values()))
    hook = module.register_forward_hook(lambda *args: calls.append(1))
    try:
        with torch.no_grad():
            layer(enc, edge_index)
            assert not calls  # inference: all relations at once, no relation module runs
            layer(enc, edge_index, weights)
            assert calls
    finally:
        hook.remove()
