"""Heterographs batched for the model: PyG's `Batch.from_data_list`, the same result in a fraction of its time.

PyG's collation is generic: for every attribute of every store it builds small tensors of sizes, slices
and increments and asks each graph for its increment (`__inc__`), about a hundred tensor operations for one
demo graph - 2 ms of a 20 ms batch-1 prediction. `batch_graphs` does the same with Python integers for the
graphs `build_heterograph` makes (and edits of them): plain tensors and strings in every store, the same
attributes in every graph. The result is a PyG `Batch` like `from_data_list`'s, with its slice and
increment dictionaries (so `to_data_list` and `get_example` work); tests/graph/test_graph_batch.py
compares every attribute. Anything else (other tensor types, sparse or 0-d tensors, a store's `batch`
or `num_nodes` set by hand, graphs with different attributes) goes through `Batch.from_data_list` itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import accumulate

import torch
from torch_geometric.data import Batch, HeteroData
from torch_geometric.data.storage import EdgeStorage, NodeStorage


def node_graphs(store: NodeStorage) -> torch.Tensor:
    """[N] the graph each node of a node store belongs to (zeros for an unbatched graph)."""
    if "batch" in store:
        return store.batch
    return torch.zeros(store.num_nodes, dtype=torch.long)


def batch_graphs(graphs: Sequence[HeteroData]) -> Batch:
    """One `Batch` of `graphs` (at least one), as `Batch.from_data_list(graphs)` makes it."""
    graphs = list(graphs)
    if not _plain(graphs):
        return Batch.from_data_list(graphs)
    out = Batch(_base_cls=HeteroData)
    out.stores_as(graphs[0])
    count = len(graphs)
    slice_dict: dict = {}
    inc_dict: dict = {}
    for out_store in out.stores:
        key = out_store._key
        stores = [_store(g, key) for g in graphs]
        nodes = [s.num_nodes for s in stores] if isinstance(stores[0], NodeStorage) else None
        attrs = stores[0].keys()  # PyG storages: keys() is their API
        for attr in attrs:
            values = [s[attr] for s in stores]
            if not isinstance(values[0], torch.Tensor):
                out_store[attr] = values
                slices, incs = torch.arange(count + 1), None
            else:
                dim = graphs[0].__cat_dim__(attr, values[0], stores[0])
                sizes = [v.shape[dim] for v in values]
                slices = torch.tensor([0, *accumulate(sizes)])
                if isinstance(stores[0], EdgeStorage) and "index" in attr:
                    shapes = [s.size() for s in stores[:-1]]  # graph i's increment: the nodes before it
                    src = [0, *accumulate(n for n, _ in shapes)]
                    dst = [0, *accumulate(n for _, n in shapes)]
                    incs = torch.tensor([[[a], [b]] for a, b in zip(src, dst, strict=True)])
                    values = values[:1] + [v + inc for v, inc in zip(values[1:], incs[1:], strict=True)]
                else:
                    incs = torch.zeros(count, dtype=torch.long)
                out_store[attr] = torch.cat(values, dim=dim)
            if key is None:  # graph-level attributes sit at the top, as PyG keeps them
                slice_dict[attr], inc_dict[attr] = slices, incs
            else:
                slice_dict.setdefault(key, {})[attr] = slices
                inc_dict.setdefault(key, {})[attr] = incs
        if nodes is not None:
            out_store.batch = (
                torch.zeros(nodes[0], dtype=torch.long)
                if count == 1
                else torch.repeat_interleave(torch.arange(count), torch.tensor(nodes))
            )
            out_store.ptr = torch.tensor([0, *accumulate(nodes)])
    out._num_graphs = count
    out._slice_dict = slice_dict
    out._inc_dict = inc_dict
    return out


def _store(graph: HeteroData, key: object):
    if key is None:
        return graph._global_store
    return graph._edge_store_dict[key] if isinstance(key, tuple) else graph._node_store_dict[key]


def _plain(graphs: list[HeteroData]) -> bool:
    """The graphs `batch_graphs` collates itself: HeteroData (not batches) with the same stores and
    attributes, every value a plain non-empty-dimensional tensor or a string, no hand-set `batch`,
    `ptr` or `num_nodes`, outside a DataLoader worker (where PyG collates into shared memory)."""
    if torch.utils.data.get_worker_info() is not None:
        return False
    first = graphs[0]
    layout = [(s._key, tuple(s.keys())) for s in first.stores]
    for g in graphs:
        if type(g) is not HeteroData or [(s._key, tuple(s.keys())) for s in g.stores] != layout:
            return False
    for _, attrs in layout:
        if any(a in ("num_nodes", "ptr") or "batch" in a for a in attrs):
            return False
    for g in graphs:
        for store in g.stores:
            for value in store.values():
                if isinstance(value, str):
                    continue
                if type(value) is not torch.Tensor or value.dim() == 0 or value.is_sparse:
                    return False
    return True
