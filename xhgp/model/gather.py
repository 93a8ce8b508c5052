"""`rows_at(table, index)`: `table[index]` for a long index of any shape, as one `index_select`.

The same rows as advanced indexing, but a cheaper backward on the CPU: indexing's gradient is an
`index_put_` with accumulation, several times the time of `index_select`'s `index_add_` for the path
attention's [U, 15] gathers of node encodings (benchmarks/README.md, the training profile)."""

from __future__ import annotations

import torch


def rows_at(table: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """[*index.shape, *table.shape[1:]]: row `index[...]` of table [R, ...]; index: long, any shape."""
    return table.index_select(0, index.reshape(-1)).view(*index.shape, *table.shape[1:])
