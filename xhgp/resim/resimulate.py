"""Re-simulating town samples: `Resimulator(bundle).run(queries)` gives every agent's simulated 6 s future.

A query names the sample's simulation step (from its timestamp: `sample_step`) and the world edits to apply
there. The work happens in one spawned worker process per Resimulator (worker.py), started on first
use and kept for the next batch. The worker keeps its replay of the recorded run between calls: samples later
than the last one continue it, an earlier one starts it again; `branches` queries are simulated at once, in
forked branches of the replay (one a core by default).
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from xhgp.errors import UserError
from xhgp.process_exit import freeze_when_worker_exits
from xhgp.resim.worker import ReplayFailed, ResimQuery, SimulatedFuture, advance_to, run_batch
from xhgp.synth.resim_bundle import ResimBundle, sumo_release
from xhgp.synth.simulate import STEP_S
from xhgp.synth.tables import BASE_TIMESTAMP_US

if TYPE_CHECKING:
    from nuscenes import NuScenes

    from xhgp.data.provider import Dataset
    from xhgp.data.scene import Scene

__all__ = [
    "IdentityError",
    "ResimQuery",
    "Resimulator",
    "SimulatedFuture",
    "identity_errors",
    "near_of",
    "sample_step",
    "timestamp_step",
    "usable_cores",
]


def timestamp_step(timestamp_us: int) -> int:
    """The simulation step of a town sample's timestamp (the step's time after BASE_TIMESTAMP_US)."""
    return round((int(timestamp_us) - BASE_TIMESTAMP_US) / (STEP_S * 1e6))


def sample_step(nusc: NuScenes, sample_token: str) -> int:
    """The simulation step of a town sample."""
    return timestamp_step(nusc.get("sample", sample_token)["timestamp"])


def near_of(scene: Scene) -> tuple[float, float]:
    """The focal agent's map position: queries keep the agents around it (a Scene reaches 80 m ahead)."""
    x, y = scene.focal.translation[:2]
    return float(x), float(y)


def usable_cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class Resimulator:
    """Re-simulation of one town dataroot; use as a context manager (or call `close`).

    branches: queries simulated at once (forked branches of the one replay; default one a usable core)."""

    def __init__(self, bundle: ResimBundle, branches: int | None = None) -> None:
        self.bundle = bundle
        self.branches = max(1, branches if branches is not None else usable_cores())
        self._stopped = False
        self._pool: ProcessPoolExecutor | None = None
        release = sumo_release()
        self.release_note = (
            None
            if release in (bundle.sumo_release, "unknown")
            else f"recorded with SUMO {bundle.sumo_release}, re-simulated with {release}: replays may differ"
        )

    def run(
        self, queries: list[ResimQuery], progress: bool = False, chunk: int = 64
    ) -> list[SimulatedFuture]:
        """Every query's simulated future, in the order given. Queries go to the worker in time order, `chunk`
        at a time (a progress bar counts them); the worker continues one replay across chunks and calls."""
        if not queries:
            return []
        order = sorted(range(len(queries)), key=lambda i: queries[i].step)
        answers: dict[int, SimulatedFuture] = {}
        with tqdm(total=len(queries), desc="resimulate", unit="sample", disable=not progress) as bar:
            for start in range(0, len(order), chunk):
                if self._stopped:
                    raise UserError(f"re-simulating {self.bundle.folder}: stopped")
                part = order[start : start + chunk]
                batch = [queries[i] for i in part]
                for i, answer in zip(part, self._batch(batch), strict=True):
                    answers[i] = answer
                bar.update(len(part))
        return [answers[i] for i in range(len(queries))]

    def warm(self, step: int) -> Future[int]:
        """Start the worker replaying up to simulation step `step` and return at once (the future gives the
        step reached): a `run` whose first sample is at `step` then branches without replaying, one before
        it replays from the start. A failed warm-up raises only from its future; the next `run` replays
        again and reports."""
        return self._worker().submit(advance_to, self.bundle.options(), step)

    def _worker(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                1, mp_context=multiprocessing.get_context("spawn"), initializer=freeze_when_worker_exits
            )
        return self._pool

    def _batch(self, batch: list[ResimQuery]) -> list[SimulatedFuture]:
        try:
            return self._worker().submit(run_batch, self.bundle.options(), batch, self.branches).result()
        except (ReplayFailed, BrokenProcessPool) as exc:
            self.close()
            why = (
                str(exc)
                if isinstance(exc, ReplayFailed)
                else "the worker died (SUMO crashed while replaying)"
            )
            raise UserError(
                f"re-simulating {self.bundle.folder}: {why}; rebuild the dataroot with `xhgp synth`, "
                "or run without re-simulation (xhgp cf run --no-resim)"
            ) from None

    def stop(self) -> None:
        """Make a `run` in another thread end after its current chunk of queries (raising UserError); for a
        caller whose other work failed. Later runs are refused too."""
        self._stopped = True

    def close(self) -> None:
        """Stop the worker processes; later calls start them again."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None

    def __enter__(self) -> Resimulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class IdentityError:
    """An unedited re-simulation against the recorded future: the largest and mean distance (metres) of the
    focal agent's box centre over the 12 future frames."""

    token: str
    max_m: float
    mean_m: float


def identity_errors(
    dataset: Dataset,
    bundle: ResimBundle,
    tokens: list[str],
    resim: Resimulator | None = None,
    progress: bool = False,
) -> list[IdentityError]:
    """Re-simulate each token with no edit and compare the focal future with the dataset's annotations."""
    own = resim is None
    resim = resim or Resimulator(bundle)
    scenes = [dataset.scene(t) for t in tokens]
    queries = [
        ResimQuery(t, sample_step(dataset.nusc, s.sample_token), near=near_of(s))
        for t, s in zip(tokens, scenes, strict=True)
    ]
    try:
        answers = resim.run(queries, progress=progress)
    finally:
        if own:
            resim.close()
    out: list[IdentityError] = []
    for token, scene, sim in zip(tokens, scenes, answers, strict=True):
        focal = sim.agents.get(bundle.sumo_id(scene.instance_token) or "")
        if sim.refused or focal is None or not np.isfinite(focal.xy).all():
            out.append(IdentityError(token, float("inf"), float("inf")))
            continue
        d = np.linalg.norm(focal.xy - scene.to_global(scene.focal.future), axis=1)
        out.append(IdentityError(token, float(d.max()), float(d.mean())))
    return out
