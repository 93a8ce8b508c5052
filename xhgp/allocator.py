"""Keep freed memory for reuse instead of handing it back to the operating system after every forward.

glibc's malloc serves a large buffer (a batch-32 forward allocates and frees dozens of 4-16 MB tensors)
from its heap only after its adaptive threshold has grown, and gives the heap's free top back to the system
whenever it exceeds the trim threshold; the next forward then touches fresh pages, and on these virtual
machines a page fault costs microseconds (a 16 MB tensor: about 4,000 of them); benchmarks/model_bench.py
measures the batch-32 forward with and without these settings (benchmarks/README.md). Freed memory then stays with the process, so its resident size stays at its peak
(which is what its peak memory already was).

`keep_freed_memory` sets both thresholds for this process (`mallopt`) and, through the environment, for the
processes it starts, unless the user chose their own malloc settings. Elsewhere than glibc it does nothing.
"""

from __future__ import annotations

import ctypes
from collections.abc import MutableMapping

MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024  # glibc's largest: buffers up to this size come from the heap
TRIM_THRESHOLD_BYTES = 1024 * 1024 * 1024  # the free top of the heap is kept up to this size
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # mallopt's parameter numbers (malloc.h)
USER_SETTINGS = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_", "GLIBC_TUNABLES")


def keep_freed_memory(environ: MutableMapping[str, str]) -> bool:
    """Set malloc's mmap and trim thresholds for this process and its children; True if set. Nothing
    changes when `environ` holds any of USER_SETTINGS or the C library has no `mallopt`."""
    if any(name in environ for name in USER_SETTINGS):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the process's own C library (find_library costs 20 ms)
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    if not (
        mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    ):
        return False
    environ["MALLOC_MMAP_THRESHOLD_"] = str(MMAP_THRESHOLD_BYTES)
    environ["MALLOC_TRIM_THRESHOLD_"] = str(TRIM_THRESHOLD_BYTES)
    return True
