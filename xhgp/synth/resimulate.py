"""Re-simulating town samples: `Resimulator(bundle).run(queries)` gives every agent's simulated 6 s future.

A query names the sample's simulation step (from its timestamp: `sample_step`) and the world edits to apply
there. The work happens in one spawned worker process per Resimulator (resim_worker.py), started on first
use and kept for the next batch; queries in one batch share one replay of the recorded run.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from xhgp.synth.resim_bundle import ResimBundle, sumo_release
from xhgp.synth.resim_worker import ResimQuery, SimulatedFuture, run_batch
from xhgp.synth.simulate import STEP_S
from xhgp.synth.tables import BASE_TIMESTAMP_US

__all__ = [
    "IdentityError",
    "ResimQuery",
    "Resimulator",
    "SimulatedFuture",
    "identity_errors",
    "near_of",
    "sample_step",
]


def sample_step(nusc, sample_token: str) -> int:
    """The simulation step of a town sample (its timestamp is the step's time after BASE_TIMESTAMP_US)."""
    timestamp = int(nusc.get("sample", sample_token)["timestamp"])
    return round((timestamp - BASE_TIMESTAMP_US) / (STEP_S * 1e6))


def near_of(scene) -> tuple[float, float]:
    """The focal agent's map position: queries keep the agents around it (a Scene reaches 80 m ahead)."""
    x, y = scene.focal.translation[:2]
    return float(x), float(y)


class Resimulator:
    """Re-simulation of one town dataroot; use as a context manager (or call `close`)."""

    def __init__(self, bundle: ResimBundle) -> None:
        self.bundle = bundle
        self._pool: ProcessPoolExecutor | None = None
        release = sumo_release()
        self.release_note = (
            None
            if release in (bundle.sumo_release, "unknown")
            else f"recorded with SUMO {bundle.sumo_release}, re-simulated with {release}: replays may differ"
        )

    def run(self, queries: list[ResimQuery]) -> list[SimulatedFuture]:
        """Every query's simulated future, in the order given (one replay for the whole batch)."""
        if not queries:
            return []
        if self._pool is None:
            self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        return self._pool.submit(run_batch, self.bundle.options(), list(queries)).result()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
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


def identity_errors(dataset, bundle: ResimBundle, tokens: list[str], resim: Resimulator | None = None,
                    batch: int = 64) -> list[IdentityError]:  # fmt: skip
    """Re-simulate each token with no edit and compare the focal future with the dataset's annotations."""
    own = resim is None
    resim = resim or Resimulator(bundle)
    out: list[IdentityError] = []
    try:
        for start in range(0, len(tokens), batch):
            chunk = tokens[start : start + batch]
            scenes = [dataset.scene(t) for t in chunk]
            queries = [
                ResimQuery(t, sample_step(dataset.nusc, s.sample_token), near=near_of(s))
                for t, s in zip(chunk, scenes, strict=True)
            ]
            for token, scene, sim in zip(chunk, scenes, resim.run(queries), strict=True):
                focal = sim.agents.get(bundle.sumo_id(scene.instance_token) or "")
                if sim.refused or focal is None:
                    out.append(IdentityError(token, float("inf"), float("inf")))
                    continue
                d = np.linalg.norm(focal.xy - scene.to_global(scene.focal.future), axis=1)
                out.append(IdentityError(token, float(np.nanmax(d)) if np.isfinite(d).all() else float("inf"),
                                         float(np.mean(d))))  # fmt: skip
    finally:
        if own:
            resim.close()
    return out
