"""Executors of a study: they run `StudyWorker.evaluate` over samples and yield each sample's rows as soon
as they are done (in any order). The driver alone writes the store.

- `LocalExecutor`: the driver's own process (1 worker) or N worker processes (spawned: the model and the
  dataset are loaded once per process; torch threads are shared out between them).
- `RayExecutor`: `ray.init(address)` - a running cluster, or a local Ray instance when no address is given;
  one actor per worker holds the model, and each task is one sample with all its variants.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Iterator
from typing import Protocol

from runner.store import ResultRow
from runner.study_worker import StudyWorker, WorkerArgs
from xhgp.errors import UserError

_WORKER: StudyWorker | None = None


class Executor(Protocol):
    name: str

    def run(self, args: WorkerArgs, tokens: list[str]) -> Iterator[list[ResultRow]]: ...


def _init(args: WorkerArgs) -> None:
    global _WORKER
    _WORKER = StudyWorker(args)


def _evaluate(token: str) -> list[ResultRow]:
    return _WORKER.evaluate(token)


def _threads(workers: int) -> int:
    return max(1, (os.cpu_count() or 1) // max(1, workers))


class LocalExecutor:
    name = "local"

    def __init__(self, workers: int = 1) -> None:
        self.workers = max(1, workers)

    def run(self, args: WorkerArgs, tokens: list[str]) -> Iterator[list[ResultRow]]:
        if not tokens:
            return
        if self.workers == 1:
            worker = StudyWorker(args)
            for token in tokens:
                yield worker.evaluate(token)
            return
        args = WorkerArgs(args.study_file, args.checkpoint, _threads(self.workers))
        pool = mp.get_context("spawn").Pool(self.workers, initializer=_init, initargs=(args,))
        try:
            yield from pool.imap_unordered(_evaluate, tokens, chunksize=1)
            pool.close()  # every task is done: let the workers exit on their own
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()


class RayExecutor:
    name = "ray"

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        self.workers = max(1, workers)
        self.address = address

    def run(self, args: WorkerArgs, tokens: list[str]) -> Iterator[list[ResultRow]]:
        if not tokens:
            return
        try:
            import ray
        except ImportError:
            raise UserError("--executor ray needs Ray: pip install 'xhgp[dist]'") from None
        started = not ray.is_initialized()
        if started:
            try:
                ray.init(address=self.address, include_dashboard=False, log_to_driver=False,
                         num_cpus=None if self.address else os.cpu_count(), configure_logging=False)  # fmt: skip
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise UserError(
                    f"cannot start or reach Ray at {self.address or 'a local instance'} ({exc})"
                ) from None
        try:
            actor = ray.remote(num_cpus=0)(StudyWorker)
            args = WorkerArgs(args.study_file, args.checkpoint, _threads(self.workers))
            actors = [actor.remote(args) for _ in range(self.workers)]
            queue = list(tokens)
            pending = {}
            for a in actors:  # two tasks in flight per actor: it never waits for the driver
                for _ in range(2):
                    if queue:
                        pending[a.evaluate.remote(queue.pop(0))] = a
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                a = pending.pop(done[0])
                if queue:
                    pending[a.evaluate.remote(queue.pop(0))] = a
                yield ray.get(done[0])
        finally:
            if started:
                ray.shutdown()


def make_executor(name: str, workers: int, address: str | None) -> Executor:
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    raise UserError(f"unknown executor {name!r}: choose local or ray")
