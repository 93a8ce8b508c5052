"""Executors: they run a worker's `evaluate` over work items (a study's samples, blocks of counterfactual
training samples) and yield each item's result as soon as it is done (in any order). The driver alone
writes the results.

A worker class is built once per process from picklable arguments (a frozen dataclass with a `threads`
field); the default is the study's `StudyWorker`.
- `LocalExecutor`: the driver's own process (1 worker) or N worker processes (spawned: the model and the
  dataset are loaded once per process; torch threads are shared out between them). The processes are not
  daemons, so a worker may start processes of its own (the re-simulation worker).
- `RayExecutor`: `ray.init(address)` - a running cluster, or a local Ray instance when no address is given;
  one actor per worker holds the model, and each task is one item.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import multiprocessing.util
import os
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Protocol

from runner.studies.worker import StudyWorker
from xhgp.errors import UserError
from xhgp.process_exit import freeze_when_worker_exits

_WORKER: Any = None
IN_FLIGHT_PER_WORKER = 2  # items submitted ahead per worker: it never waits for the driver


class Executor(Protocol):
    """Runs a study's work items on workers built once each from `args`; results in any order."""

    name: str

    def run(self, args: object, items: list, worker: type = StudyWorker) -> Iterator[Any]:
        """Each item's `worker.evaluate` result, as the items finish."""


def _init(worker: type, args: object) -> None:
    global _WORKER
    freeze_when_worker_exits()
    _WORKER = worker(args)
    close = getattr(_WORKER, "close", None)
    if close:  # before the process joins its children at exit: a worker's own pool must be told to end first
        mp.util.Finalize(_WORKER, close, exitpriority=100)  # before the queues (10)


def _evaluate(item: object) -> object:
    return _WORKER.evaluate(item)


def _threads(workers: int) -> int:
    """Torch threads of each of `workers` processes: the cores shared out, at most XHGP_THREADS."""
    share = max(1, (os.cpu_count() or 1) // max(1, workers))
    limit = os.environ.get("XHGP_THREADS", "")
    return min(share, int(limit)) if limit.isdigit() and int(limit) > 0 else share


class LocalExecutor:
    """Local worker processes (one in this process when `workers` is 1)."""

    name = "local"

    def __init__(self, workers: int = 1) -> None:
        self.workers = max(1, workers)

    def run(self, args: object, items: list, worker: type = StudyWorker) -> Iterator[Any]:
        """Each item's `worker.evaluate` result, as the items finish."""
        if not items:
            return
        if self.workers == 1:
            one = worker(args)
            for item in items:
                yield one.evaluate(item)
            close = getattr(one, "close", None)
            if close:
                close()
            return
        args = dataclasses.replace(args, threads=_threads(self.workers))
        pool = ProcessPoolExecutor(
            self.workers, mp_context=mp.get_context("spawn"), initializer=_init, initargs=(worker, args)
        )
        queue = list(reversed(items))
        pending = set()
        try:
            while queue or pending:
                while queue and len(pending) < IN_FLIGHT_PER_WORKER * self.workers:
                    pending.add(pool.submit(_evaluate, queue.pop()))
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)


class RayExecutor:
    """Ray actors on a cluster (`address`) or a local Ray started for the run."""

    name = "ray"

    def __init__(self, workers: int = 1, address: str | None = None) -> None:
        self.workers = max(1, workers)
        self.address = address

    def run(self, args: object, items: list, worker: type = StudyWorker) -> Iterator[Any]:
        """Each item's `worker.evaluate` result, as the items finish."""
        if not items:
            return
        try:
            import ray
        except ImportError:
            raise UserError("--executor ray needs Ray: pip install 'xhgp[dist]'") from None
        started = not ray.is_initialized()
        if started:
            try:
                ray.init(
                    address=self.address,
                    include_dashboard=False,
                    log_to_driver=False,
                    num_cpus=None if self.address else os.cpu_count(),
                    configure_logging=False,
                )
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise UserError(
                    f"cannot start or reach Ray at {self.address or 'a local instance'} ({exc})"
                ) from None
        try:
            actor = ray.remote(num_cpus=0)(worker)
            args = dataclasses.replace(args, threads=_threads(self.workers))
            actors = [actor.remote(args) for _ in range(self.workers)]
            queue = list(items)
            pending = {}
            for a in actors:
                for _ in range(IN_FLIGHT_PER_WORKER):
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
    """The executor `name` names: "local" (`workers` processes; 1: this process) or "ray" (`address`: a
    running cluster, None: a local Ray instance)."""
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(workers, address)
    raise UserError(f"unknown executor {name!r}: choose local or ray")
