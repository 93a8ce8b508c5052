"""`batch_graphs` makes what PyG's `Batch.from_data_list` makes, attribute for attribute."""

from __future__ import annotations

import torch
from torch_geometric.data import Batch

from xhgp.graph import build_heterograph, ensure_agent_futures
from xhgp.graph_batch import batch_graphs
from xhgp.graph_schema import SUCC, V2V


def _same(value, expected, where: str) -> None:
    if isinstance(expected, torch.Tensor):
        assert isinstance(value, torch.Tensor) and value.dtype == expected.dtype, where
        torch.testing.assert_close(value, expected, rtol=0, atol=0, equal_nan=True, msg=where)
    elif isinstance(expected, dict):
        assert value.keys() == expected.keys(), where
        for k in expected:
            _same(value[k], expected[k], f"{where}.{k}")
    else:
        assert value == expected, where


def assert_same_batch(batch: Batch, expected: Batch) -> None:
    assert type(batch) is type(expected) and batch.num_graphs == expected.num_graphs
    assert [s._key for s in batch.stores] == [s._key for s in expected.stores]
    for store, reference in zip(batch.stores, expected.stores, strict=True):
        assert sorted(store.keys()) == sorted(reference.keys()), store._key
        attrs = reference.keys()
        for attr in attrs:
            _same(store[attr], reference[attr], f"{store._key}.{attr}")
    _same(batch._slice_dict, expected._slice_dict, "slices")
    _same(batch._inc_dict, expected._inc_dict, "increments")


def test_the_batch_is_pygs_for_one_and_for_many_graphs(demo_scenes):
    graphs = [build_heterograph(s) for s in demo_scenes[:7]]
    for chunk in (graphs[:1], graphs):
        batch = batch_graphs(chunk)
        assert_same_batch(batch, Batch.from_data_list(chunk))
        for store, first in zip(batch.stores, chunk[0].stores, strict=True):  # copies, as PyG's
            attrs = first.keys()  # PyG storages: keys() is their API
            for attr in attrs:
                if isinstance(first[attr], torch.Tensor):
                    assert store[attr].data_ptr() != first[attr].data_ptr(), f"{store._key}.{attr}"
        for graph, back in zip(chunk, batch.to_data_list(), strict=True):
            for store, restored in zip(graph.stores, back.stores, strict=True):
                attrs = store.keys()
                for attr in attrs:
                    _same(restored[attr], store[attr], f"{store._key}.{attr}")


def test_edited_graphs_with_extra_attributes_and_empty_edge_sets(demo_scenes):
    graphs = [ensure_agent_futures(build_heterograph(s)) for s in demo_scenes[:4]]
    for g in graphs:
        g[SUCC].message_mask = torch.arange(g[SUCC].edge_index.shape[1]) % 2 == 0
    graphs[1][V2V].edge_index = graphs[1][V2V].edge_index[:, :0]
    assert_same_batch(batch_graphs(graphs), Batch.from_data_list(graphs))


def test_graphs_it_does_not_handle_go_through_pyg(demo_scenes):
    graphs = [build_heterograph(s) for s in demo_scenes[:3]]
    graphs[2][SUCC].message_mask = torch.ones(graphs[2][SUCC].edge_index.shape[1], dtype=torch.bool)
    # one graph has an attribute the others lack: PyG's own error, not a silent difference
    try:
        expected = Batch.from_data_list(graphs)
    except Exception as error:
        try:
            batch_graphs(graphs)
        except type(error):
            pass
        else:
            raise AssertionError("batch_graphs accepted graphs PyG refuses") from None
    else:
        assert_same_batch(batch_graphs(graphs), expected)
    graphs = [build_heterograph(s) for s in demo_scenes[:2]]
    graphs[0]["lane"].num_nodes = graphs[0]["lane"].x.shape[0]
    graphs[1]["lane"].num_nodes = graphs[1]["lane"].x.shape[0]
    assert_same_batch(batch_graphs(graphs), Batch.from_data_list(graphs))
