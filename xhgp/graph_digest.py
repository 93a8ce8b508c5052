"""A heterograph's content as a short digest: two graphs with the same digest hold the same tensors and the
same stable ids, so a model that reads only its graph (XHGP) predicts them alike at the same stream and
seed - what lets a study predict each distinct perceived scene once (a lane recall of 1, agent recall on a
sample with no agent near: the factual graph again)."""

from __future__ import annotations

import hashlib

import torch
from torch_geometric.data import HeteroData


def graph_digest(graph: HeteroData) -> str:
    """32 hex digits over every store's attributes in name order: each tensor's dtype, shape and bytes, and
    any other attribute (the stable ids) by its repr."""
    h = hashlib.blake2b(digest_size=16)
    for store in graph.stores:
        h.update(repr(getattr(store, "_key", None)).encode())
        for name in sorted(store.keys()):
            value = store[name]
            h.update(name.encode())
            if isinstance(value, torch.Tensor):
                h.update(f"{value.dtype}{tuple(value.shape)}".encode())
                h.update(value.detach().contiguous().cpu().numpy().tobytes())
            else:
                h.update(repr(value).encode())
    return h.hexdigest()
