"""Softmax and sums over groups of rows: PyG's `softmax(src, index)` and `scatter(..., reduce="sum")` for a
one-dimensional group index, as the same ATen operations without PyG's dispatch.

PyG's functions check and dispatch in Python on every call (typing flags, compilation state, ONNX export,
the CSR variant), about 0.1 ms each, three to five times per batch-1 forward; these run the operations PyG
runs on the CPU without torch-scatter (`scatter_reduce_` "amax" without self, `index_select`, `exp`,
`scatter_add_`, + 1e-16), so the numbers are PyG's (tests/model/test_groups.py compares them).
"""

from __future__ import annotations

import torch


def group_softmax(values: torch.Tensor, group: torch.Tensor, groups: int) -> torch.Tensor:
    """values [E] softmaxed within each group: group [E] long in 0..groups-1. Returns [E]."""
    largest = values.new_zeros(groups).scatter_reduce_(
        0, group, values.detach(), reduce="amax", include_self=False
    )
    out = (values - largest.index_select(0, group)).exp()
    total = values.new_zeros(groups).scatter_add_(0, group, out) + 1e-16
    return out / total.index_select(0, group)


def group_sum(values: torch.Tensor, group: torch.Tensor, groups: int) -> torch.Tensor:
    """values [E, C] summed per group: group [E] long in 0..groups-1. Returns [groups, C] (zeros for an
    empty group)."""
    index = group.view(-1, 1).expand_as(values)
    return values.new_zeros(groups, values.shape[1]).scatter_add_(0, index, values)
