"""`PackedBatcher` makes what PyG's collation makes of the same graphs, attribute for attribute."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch_geometric.data import Batch
from torch_geometric.loader import DataLoader

from tests.graph.test_graph_batch import _same, assert_same_batch
from xhgp.graph import build_heterograph, graph_agents, with_agent_futures
from xhgp.packed_batches import PackedBatcher, PackedSource, PackedTrainingSet
from xhgp.packed_graphs import PackedSplit, pack_graphs


def _some_futures(scene) -> dict[str, np.ndarray]:
    """Made-up futures for every other agent but the first of each kind (left unknown)."""
    rng = np.random.default_rng(0)
    agents = [a for group in graph_agents(scene).values() for a in group[1:]]
    return {a.instance_token: rng.normal(size=(12, 2)).astype(np.float32) for a in agents}


@pytest.fixture(scope="module")
def splits(demo_scenes, tmp_path_factory):
    """A split without agent futures (as factual samples may be) and one with them (counterfactuals)."""
    folder = tmp_path_factory.mktemp("packed")
    scenes = demo_scenes[:6]
    plain, futures = folder / "plain", folder / "futures"
    plain.mkdir()
    futures.mkdir()
    pack_graphs(plain / "packed.pt", [s.token for s in scenes], [build_heterograph(s) for s in scenes])
    pack_graphs(
        futures / "packed.pt",
        [f"v|{s.token}" for s in scenes],
        [with_agent_futures(build_heterograph(s), s, _some_futures(s)) for s in scenes],
    )
    return PackedSplit(plain), PackedSplit(futures)


def test_one_source_batches_as_pyg_collates_its_graphs(splits):
    plain, _ = splits
    batcher = PackedBatcher([PackedSource(plain)])
    for picks in ([3], [0, 1, 2, 3, 4, 5], [5, 2, 2, 0]):
        batch = batcher.batch([(0, i) for i in picks])
        assert_same_batch(batch, Batch.from_data_list([plain[i] for i in picks]))
        assert batch.token == [plain.tokens[i] for i in picks]


def test_factual_and_counterfactual_sources_mix_with_unknown_futures_and_flags(splits):
    plain, futures = splits
    sources = [PackedSource(plain, True, False), PackedSource(futures, True, True)]
    batcher = PackedBatcher(sources)
    picks = [(1, 2), (0, 4), (1, 0), (0, 0)]
    batch = batcher.batch(picks)
    graphs = [sources[s].graph(i) for s, i in picks]
    assert_same_batch(batch, Batch.from_data_list(graphs))
    assert batch.counterfactual.tolist() == [True, False, True, False]
    assert torch.isnan(batch["vehicle"].future[batch["vehicle"].batch == 1]).all()  # factual: unknown
    for graph, back in zip(graphs, batch.to_data_list(), strict=True):
        for store, restored in zip(graph.stores, back.stores, strict=True):
            attrs = store.keys()  # PyG storages: keys() is their API
            for attr in attrs:
                _same(restored[attr], store[attr], f"{store._key}.{attr}")


def test_batches_are_copies_so_augmentation_cannot_touch_the_packed_data(splits):
    plain, _ = splits
    before = plain[1]["lane"].x.clone()
    batch = PackedBatcher([PackedSource(plain)]).batch([(0, 1)])
    batch["lane"].x.mul_(0.0)
    torch.testing.assert_close(plain[1]["lane"].x, before, rtol=0, atol=0)


def test_the_loader_draws_the_order_of_a_dataloader_over_the_same_samples(splits):
    plain, futures = splits
    sources = [PackedSource(plain, True, False), PackedSource(futures, True, True)]
    data = PackedTrainingSet(sources)
    assert len(data) == 12 and data.locate(7) == (1, 1)
    ours = data.loader(5, shuffle=True, generator=torch.Generator().manual_seed(3))
    pygs = DataLoader(data, batch_size=5, shuffle=True, generator=torch.Generator().manual_seed(3))
    for batch, expected in zip(ours, pygs, strict=True):
        assert_same_batch(batch, expected)
    with pytest.raises(IndexError):
        data.locate(12)
