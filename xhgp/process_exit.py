"""Leaving a process without the interpreter's last walk over everything it loaded.

At exit CPython runs a last cyclic garbage collection over every object still alive. A process holding
torch, PyG and the devkit has millions: an `xhgp` command's exit took 0.6-0.7 s after `cf run`'s imports
(torch alone 0.4 s), a spawned worker's 1.2-1.3 s, frozen 0.2-0.3 s (benchmarks/README.md), time in which
nothing is left to do: the process's
memory goes back to the operating system anyway. `gc.freeze()` moves the objects alive at that moment out
of the collector's reach. Everything else of an exit still happens: atexit handlers and multiprocessing's
finalizers (a pool's workers told to stop, queues flushed), reference-count finalisation of what is freed.
Only objects in reference cycles are then left to the operating system, without their `__del__`: every
file the lab writes is closed by the code that wrote it.
"""

from __future__ import annotations

import gc
import multiprocessing.util
import sys


def exit_now(code: int) -> None:
    """The command line's last act: freeze what is alive and exit with `code` (stdout flushed first)."""
    sys.stdout.flush()
    gc.freeze()
    sys.exit(code)


def freeze_when_worker_exits() -> None:
    """In a multiprocessing worker (a pool's initializer): freeze what is alive once the worker's own
    finalizers have run (exit priority 0: after a pool's queues, at 10, and a worker's own shutdown)."""
    multiprocessing.util.Finalize(None, gc.freeze, exitpriority=0)
