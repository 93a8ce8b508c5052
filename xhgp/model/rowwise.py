"""Row-exact layers: a row's output does not depend on how many other rows share the call, or where it sits.

On the CPU, MKL chooses its matrix-product kernel by the shape of the whole call and splits a call between
threads by rows. On its AVX2 path (every CPU without AVX-512, and `MKL_ENABLE_INSTRUCTIONS=AVX2`) a row's
rounding then depends on the number of rows in the call and, with two or more threads, on the row's
position; on the AVX-512 path it did so for calls of up to 15 rows. A graph predicted alone would get other
roundings than the same graph inside a batch, and one rounding can tip a discrete choice (a traversal step,
a k-means assignment).

`linear(x, weight, bias, exact=True)` therefore computes every row the same way: the rows are cut into
blocks of exactly `BLOCK_ROWS` (zero rows complete the last), all blocks go through one batched product
whose blocks each see the same kernel, and MKL runs it on one thread of the calling thread
(`mkl_set_num_threads_local`), so no block is split between threads. A product with one output column is an
element-wise product summed per row. Measured (benchmarks/rowwise_bench.py): 1.5-3x the time of
`F.linear` for the model's larger products (12.5x for 32,000 rows of 5 inputs), 1.07x for a whole batch-32
forward. Training does not need this and passes `exact=False` (`F.linear`).

`elu`, `sigmoid`, `softplus` and `fourth_power` are computed the same way at every position. ATen runs an
element-wise function over a contiguous tensor in vectors and the last few elements one by one; for
`F.elu`, `torch.sigmoid`, `F.softplus` and `x ** 4` the two paths round differently, so an element's value
depends on whether the tensor's length puts it in the tail - on its batch. These are built from functions
whose tail goes through the same vector code (`exp`, `expm1`, `log1p`, `tanh`) or that round exactly
(products, sums). A strided input, such as a column, goes one by one everywhere and is safe either way.

Verified by tests/model/test_batch_independence.py on both kernel paths (.ci/run runs it again with
`ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2`).
"""

from __future__ import annotations

import ctypes
import functools
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch
from torch import nn

BLOCK_ROWS = 64
_held = threading.local()  # `.depth`: how many `one_blas_thread` blocks this thread is inside


@functools.cache
def _mkl_set_num_threads_local() -> ctypes._CFuncPtr | None:
    """MKL's thread-local thread count setter in torch's own library, or None (a torch without MKL).
    The exported symbol is MKL's Fortran entry point: it takes a pointer to the count."""
    library = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    try:
        setter = ctypes.CDLL(str(library)).mkl_set_num_threads_local
    except (OSError, AttributeError):
        return None
    setter.restype = ctypes.c_int
    setter.argtypes = [ctypes.POINTER(ctypes.c_int)]
    return setter


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """MKL uses one thread for calls made by this thread inside the block (other threads and ATen's own
    parallel loops are untouched). Without MKL, nothing changes. Nested blocks cost nothing: only the
    outermost sets and restores MKL's thread-local count, so a forward can hold it once for all its
    products."""
    setter = _mkl_set_num_threads_local()
    depth = getattr(_held, "depth", 0)
    if setter is None or depth:
        _held.depth = depth + 1
        try:
            yield
        finally:
            _held.depth = depth
        return
    previous = setter(ctypes.byref(ctypes.c_int(1)))  # 0 = no thread-local setting
    _held.depth = 1
    try:
        yield
    finally:
        _held.depth = 0
        setter(ctypes.byref(ctypes.c_int(previous)))


def padded_rows(n: int) -> int:
    """The rows of a row-exact product of `n` rows: whole blocks of BLOCK_ROWS."""
    return -(-n // BLOCK_ROWS) * BLOCK_ROWS


def block_product(rows: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """rows @ weight.T, row-exact. rows: [padded_rows(n), F_in] (whole blocks); weight: [F_out, F_in].
    Returns [rows, F_out]. The caller holds `one_blas_thread()`."""
    blocks = rows.shape[0] // BLOCK_ROWS
    out = torch.bmm(
        rows.view(blocks, BLOCK_ROWS, weight.shape[1]), weight.t().unsqueeze(0).expand(blocks, -1, -1)
    )
    return out.view(rows.shape[0], weight.shape[0])


def linear(
    x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None = None, *, exact: bool = True
) -> torch.Tensor:
    """x @ weight.T + bias. x: [..., F_in]; weight: [F_out, F_in]; bias: [F_out]. Returns [..., F_out].

    exact: every row computed alike however many rows share the call (see the module docstring); CPU
    tensors only (elsewhere, and with exact=False, it is `F.linear`)."""
    if not exact or x.device.type != "cpu":
        return nn.functional.linear(x, weight, bias)
    lead, f_in = x.shape[:-1], x.shape[-1]
    rows = x.reshape(-1, f_in)
    if weight.shape[0] == 1:
        out = (rows * weight[0]).sum(-1, keepdim=True)
    else:
        n = rows.shape[0]
        if padded_rows(n) != n:
            rows = nn.functional.pad(rows, (0, 0, 0, padded_rows(n) - n))
        with one_blas_thread():
            out = block_product(rows, weight)[:n]
    if bias is not None:
        out = out + bias
    return out.view(*lead, weight.shape[0])


class RowLinear(nn.Linear):
    """`nn.Linear` (same parameters and state-dict keys) that is row-exact in eval mode. x: [..., F_in]."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return linear(x, self.weight, self.bias, exact=not self.training)


def zero_layer(inputs: int, outputs: int) -> RowLinear:
    """A RowLinear whose weights and bias start at nought (its output: exactly 0), for a head that must leave
    the model it is added to as it was, bit for bit, until trained."""
    layer = RowLinear(inputs, outputs)
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()
    return layer


def elu(x: torch.Tensor) -> torch.Tensor:
    """ELU (alpha 1) computed the same way at every position (`F.elu`'s vectorised and scalar tail paths
    round differently, so its result depends on where an element sits in the tensor)."""
    return torch.where(x > 0, x, torch.expm1(x))


def sigmoid(x: torch.Tensor) -> torch.Tensor:
    """The logistic function, the same at every position (see the module docstring): (1 + tanh(x / 2)) / 2,
    finite with a finite gradient everywhere."""
    return 0.5 * (torch.tanh(0.5 * x) + 1.0)


SOFTPLUS_LINEAR_ABOVE = 20.0  # F.softplus' threshold: above it softplus(x) is x to float precision


def softplus(x: torch.Tensor) -> torch.Tensor:
    """log(1 + e^x), the same at every position (see the module docstring); x itself above
    SOFTPLUS_LINEAR_ABOVE, as `F.softplus`."""
    below = torch.log1p(torch.exp(x.clamp(max=SOFTPLUS_LINEAR_ABOVE)))
    return torch.where(x > SOFTPLUS_LINEAR_ABOVE, x, below)


def fourth_power(x: torch.Tensor) -> torch.Tensor:
    """x ** 4, the same at every position (see the module docstring)."""
    squared = x * x
    return squared * squared
