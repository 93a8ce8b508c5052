"""The one inference path: compiled inputs (Scene + graph + seed) -> typed `Prediction`s keyed by stable ids.

`predict`, `eval`, the runner, studies, explanations and the benchmarks all call `predict_samples`.
"""

from xhgp.inference.predict import InferenceInput, predict_samples
from xhgp.inference.prediction import EdgeWeights, LayerAttention, Prediction, TypeWeights

__all__ = ["EdgeWeights", "InferenceInput", "LayerAttention", "Prediction", "TypeWeights", "predict_samples"]
