"""The one inference path: compiled inputs (Scene + graph + seed) -> typed `Prediction`s keyed by stable ids.

`predict`, `eval`, the runner, studies, explanations and the benchmarks all call `predict_samples` for XHGP
(training's validation and the benchmarks' raw-forward rows, on batches without Scenes, its `forward_pass`);
the runner reads every model - XHGP, the devkit's physics baselines, a user's model - through the
`Predictor` protocol (docs/predictors.md).
"""

from xhgp.inference.predict import InferenceInput, forward_pass, predict_samples
from xhgp.inference.prediction import EdgeWeights, LayerAttention, ModeLeader, Prediction, TypeWeights
from xhgp.inference.predictor import Capability, Predictor, PredictorInfo, XHGPPredictor

__all__ = [
    "Capability",
    "EdgeWeights",
    "InferenceInput",
    "LayerAttention",
    "ModeLeader",
    "Prediction",
    "Predictor",
    "PredictorInfo",
    "TypeWeights",
    "XHGPPredictor",
    "forward_pass",
    "predict_samples",
]
