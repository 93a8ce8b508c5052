"""Candidates for a row-exact product of few inputs (the decoder's latent part: 32,000 rows x 5 -> 128).

    python benchmarks/investigations/rowwise_small_inputs_bench.py
    ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2 python benchmarks/investigations/rowwise_small_inputs_bench.py

For each candidate: ms (median of 9, all candidates interleaved, 2 threads), the ratio to `F.linear` in the
same run, and whether a row comes out alike alone, in any number of rows and at any position.
"""

from __future__ import annotations

import statistics
import time

import torch

from xhgp.model.rowwise import one_blas_thread


def blocked(x, w, b, block):
    n, f = x.shape
    blocks = -(-n // block)
    if blocks * block != n:
        x = torch.cat([x, x.new_zeros(blocks * block - n, f)])
    with one_blas_thread():
        out = torch.bmm(x.view(blocks, block, f), w.t().unsqueeze(0).expand(blocks, -1, -1))
    return out.view(blocks * block, -1)[:n] + b


def elementwise(x, w, b):
    out = x[:, 0:1] * w[:, 0]
    for k in range(1, x.shape[1]):
        out = out + x[:, k : k + 1] * w[:, k]
    return out + b


def contiguous_w(x, w, b):
    return blocked(x, w.contiguous(), b, 64)


CANDIDATES = {
    "bmm 64 (today)": lambda x, w, b: blocked(x, w, b, 64),
    "bmm 64, weight contiguous": contiguous_w,
    "bmm 256": lambda x, w, b: blocked(x, w, b, 256),
    "bmm 1024": lambda x, w, b: blocked(x, w, b, 1024),
    "bmm 4096": lambda x, w, b: blocked(x, w, b, 4096),
    "elementwise mul+add": elementwise,
}


def exact(fn, f_in=5, f_out=128):
    g = torch.Generator().manual_seed(1)
    w = torch.randn(f_out, 128 + f_in, generator=g)[:, 128:]
    b = torch.randn(f_out, generator=g)
    rows = torch.randn(9000, f_in, generator=g)
    alone = torch.cat([fn(rows[i : i + 1], w, b) for i in range(0, 9000, 97)])
    for n in (1, 2, 15, 63, 64, 65, 255, 256, 257, 1000, 1023, 1024, 1025, 4097, 9000):
        together = fn(rows[:n], w, b)
        if not torch.equal(together[list(range(0, n, 97))], alone[: len(range(0, n, 97))]):
            return f"differs at {n} rows"
        if not torch.equal(fn(rows[:n].flip(0), w, b).flip(0), together):
            return f"position matters at {n} rows"
    return "exact"


def main() -> None:
    torch.set_num_threads(2)
    x = torch.randn(32000, 5)
    w = torch.randn(128, 133)[:, 128:]
    b = torch.randn(128)
    times = {k: [] for k in CANDIDATES}
    times["F.linear"] = []
    for _ in range(9):
        for k, fn in CANDIDATES.items():
            t = time.perf_counter()
            fn(x, w, b)
            times[k].append(time.perf_counter() - t)
        t = time.perf_counter()
        torch.nn.functional.linear(x, w, b)
        times["F.linear"].append(time.perf_counter() - t)
    base = statistics.median(times["F.linear"])
    for k, ts in times.items():
        m = statistics.median(ts)
        print(
            f"{k:28s} {m * 1e3:7.2f} ms  {m / base:5.1f}x F.linear   {exact(CANDIDATES[k]) if k in CANDIDATES else ''}"
        )


if __name__ == "__main__":
    main()
