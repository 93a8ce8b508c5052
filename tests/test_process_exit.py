"""A pool worker that freezes what is alive at its exit still runs its finalizers and answers as before."""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from xhgp.process_exit import freeze_when_worker_exits


def _start(marker: str) -> None:
    freeze_when_worker_exits()
    mp.util.Finalize(None, Path(marker).write_text, args=("finalized",), exitpriority=100)


def _square(x: int) -> int:
    return x * x


def test_a_frozen_exit_keeps_the_workers_answers_and_finalizers(tmp_path):
    marker = tmp_path / "finalized"
    with ProcessPoolExecutor(
        1, mp_context=mp.get_context("spawn"), initializer=_start, initargs=(str(marker),)
    ) as pool:
        assert list(pool.map(_square, range(5))) == [0, 1, 4, 9, 16]
    assert marker.read_text() == "finalized"  # the worker ran its shutdown before it left
