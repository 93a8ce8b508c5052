"""The benchmarks' one timer (imported by the scripts beside it, which run as `python benchmarks/X.py`)."""

from __future__ import annotations

import time


def timed(fn, repeats: int = 1, warmup: bool = False) -> float:
    """Mean seconds of `repeats` calls of `fn()`; with `warmup`, after one untimed call that pays the start-up
    (datasets, maps, off-road rasters, the first forward)."""
    if warmup:
        fn()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - t0) / repeats
