"""The predictions of `--predictor true-future` (xhgp.inference.true_future): each factual sample's recorded
future and each variant's ground truth (re-simulated for world edits, recorded for perception edits) as one
mode of probability 1, in the shape `predict_factual_and_variants` gives a model's."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dsl.compiler import CompiledVariant
from runner.factual_and_variants import PairedPredictions
from runner.ground_truth import NONE, GroundTruth
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.inference.prediction import Prediction


def one_mode(scene: Scene, future: np.ndarray, seed: int) -> Prediction:
    """`future` [12, 2] (metres, `scene`'s agent frame) as a one-mode prediction of `scene`."""
    local = np.asarray(future, np.float64)[None]
    return Prediction.of_modes(scene.token, seed, local, scene.to_global(local), np.ones(1))


def true_futures(
    bases: Mapping[str, Scene],
    variants: Sequence[CompiledVariant],
    truths: Mapping[str, GroundTruth | None],
    seed: int,
    noise_seeds: Sequence[int] = (),
    keep_going: bool = False,
) -> PairedPredictions:
    """The true futures of `bases` (by token; the same at every noise seed: the truth has no noise) and of
    `variants` (`truths` by variant id; None: re-simulation is off). A variant without a true future raises,
    or with `keep_going` is None with the reason in `failures`."""
    factual = {t: one_mode(s, s.focal.future, seed) for t, s in bases.items()}
    noise = tuple({t: one_mode(s, s.focal.future, n) for t, s in bases.items()} for n in noise_seeds)
    predictions: list[Prediction | None] = []
    failures: dict[int, str] = {}
    for i, c in enumerate(variants):
        truth = truths.get(c.variant.id)
        if truth is None or truth.source == NONE or truth.future is None:
            why = "re-simulation is off (--no-resim)" if truth is None else truth.reason
            if not keep_going:
                raise UserError(f"variant {c.variant.id}: no true future: {why}")
            predictions.append(None)
            failures[i] = f"no true future: {why}"
            continue
        predictions.append(one_mode(c.scene, truth.future, seed))
    return PairedPredictions(factual, noise, tuple(predictions), failures)
