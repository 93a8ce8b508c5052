"""Accuracy of one prediction against the recorded future, with nuscenes-devkit's own metric classes
(`MinADEK`, `MinFDEK`, `MissRateTopK` at 2 m, and the off-road rate through `LightOffRoadRate`, which gives
the stock metric's numbers), in global coordinates as the devkit scores them.

An edit can make the recorded future no longer the right answer (a car stopped on the focal path): these
numbers then measure distance to what happened in the factual world, not error.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np
from nuscenes.eval.prediction.data_classes import Prediction as DevkitPrediction
from nuscenes.prediction import PredictHelper

from xhgp.data.scene import Scene
from xhgp.inference import Prediction
from xhgp.metrics.measures import ACCURACY_METRICS, BY_NAME, DEVKIT, devkit_values
from xhgp.metrics.offroad import light_prediction_config


class AccuracyScorer:
    """Scores Predictions of one dataset (the off-road raster of its maps is built once)."""

    def __init__(self, helper: PredictHelper) -> None:
        self.metrics = {m.name: m for m in light_prediction_config(helper).metrics}

    def score(
        self,
        scene: Scene,
        prediction: Prediction,
        truth: np.ndarray | None = None,
        metrics: Collection[str] = ACCURACY_METRICS,
    ) -> dict[str, float]:
        """{metric name: value} of `metrics` (names of ACCURACY_METRICS, all by default) for one sample against
        `truth` ([12, 2] metres, agent frame; by default the Scene's recorded future). The off-road rate, a
        spline fit per mode that does not read the truth, is computed only when asked for."""
        known = {m.name for m in DEVKIT}
        unknown = sorted(set(metrics) - known)
        if unknown:
            raise ValueError(f"unknown accuracy metric(s) {unknown}; known: {sorted(known)}")
        truth = scene.to_global(scene.focal.future if truth is None else truth)
        ours = DevkitPrediction(
            scene.instance_token,
            scene.sample_token,
            prediction.modes_global,
            prediction.probabilities.astype(float),
        )
        rows = {}
        for name in metrics:  # each devkit metric once: one row holds every k (xhgp.metrics.measures)
            metric = BY_NAME[name].devkit[0]
            if metric not in rows:
                rows[metric] = np.asarray(self.metrics[metric](truth, ours)).reshape(-1)
        return devkit_values(rows, tuple(metrics))
