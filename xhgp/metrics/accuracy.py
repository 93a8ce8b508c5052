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
from xhgp.metrics.offroad import light_prediction_config

ACCURACY_METRICS = ("minADE_5", "minADE_10", "MissRate_5", "MissRate_10", "minFDE_1", "OffRoadRate")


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
        unknown = sorted(set(metrics) - set(ACCURACY_METRICS))
        if unknown:
            raise ValueError(f"unknown accuracy metric(s) {unknown}; known: {list(ACCURACY_METRICS)}")
        truth = scene.to_global(scene.focal.future if truth is None else truth)
        ours = DevkitPrediction(
            scene.instance_token,
            scene.sample_token,
            prediction.modes_global,
            prediction.probabilities.astype(float),
        )
        ade = self.metrics["MinADEK"](truth, ours)[0]  # k = 1, 5, 10
        fde = self.metrics["MinFDEK"](truth, ours)[0]
        miss = self.metrics["MissRateTopK_2"](truth, ours)[0]
        values = {
            "minADE_5": float(ade[1]),
            "minADE_10": float(ade[2]),
            "MissRate_5": float(miss[1]),
            "MissRate_10": float(miss[2]),
            "minFDE_1": float(fde[0]),
        }
        if "OffRoadRate" in metrics:
            values["OffRoadRate"] = float(np.asarray(self.metrics["OffRoadRate"](truth, ours)).ravel()[0])
        return {m: values[m] for m in metrics}
