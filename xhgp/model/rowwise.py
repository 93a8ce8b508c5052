"""Row-wise layers whose output for a row does not depend on how many other rows share the call.

On the CPU, MKL picks other kernels for matrix products with few rows (here up to 15 rows, depending on the
shape) and computes a product with one output column as a matrix-vector product whose rounding depends on
the row's position. A graph predicted alone would then get other float roundings than the same graph inside
a batch, and a rounding can tip a discrete choice (a traversal step, a k-means assignment). These helpers
make every row's arithmetic the same however it is batched:

- `padded(fn, *tensors)` runs `fn` on inputs padded with zero rows to at least `MIN_ROWS` (dim 0) and
  returns the real rows;
- `RowLinear` is an `nn.Linear` (same parameters and state-dict keys) that pads its input, and computes a
  single output column as an element-wise product summed per row;
- `elu` is ELU computed the same way at every position.

Measured on torch 2.13 (MKL 2024.2, AVX-512): with these, a sample's modes, probabilities and traversals
are bit-identical alone and anywhere in a batch (tests/model/test_batch_independence.py).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

MIN_ROWS = 16


def _pad(x: torch.Tensor, rows: int) -> torch.Tensor:
    if x.shape[0] >= rows:
        return x
    return torch.cat([x, x.new_zeros(rows - x.shape[0], *x.shape[1:])])


def padded(fn: Callable, *tensors: torch.Tensor) -> torch.Tensor | tuple:
    """fn(*tensors) computed on at least MIN_ROWS rows (zero rows appended), sliced back to the real rows.
    Every tensor must have the same number of rows (dim 0); `fn` must treat rows independently."""
    n = tensors[0].shape[0]
    if n >= MIN_ROWS:
        return fn(*tensors)
    out = fn(*(_pad(t, MIN_ROWS) for t in tensors))
    if isinstance(out, tuple):
        return tuple(o[:n] if isinstance(o, torch.Tensor) else o for o in out)
    return out[:n]


class RowLinear(nn.Linear):
    """`nn.Linear` whose result for a row is independent of the other rows of the call. x: [N, ..., F_in]."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.out_features == 1:
            out = (x * self.weight[0]).sum(-1, keepdim=True)
            return out + self.bias if self.bias is not None else out
        return padded(super().forward, x)


def elu(x: torch.Tensor) -> torch.Tensor:
    """ELU (alpha 1) computed the same way at every position (`F.elu`'s vectorised and scalar tail paths
    round differently, so its result depends on where an element sits in the tensor)."""
    return torch.where(x > 0, x, torch.expm1(x))
