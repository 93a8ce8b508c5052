"""Two nuscenes-devkit `Aggregator`s beside its `RowMean`, for figures that a few samples do not move: the
median of each column, and each column's mean without its largest values (the worst samples of an error).

A mean minADE_5 over a few hundred samples moves by several centimetres between run seeds when a handful of
routes flip; the median and the trimmed mean show whether two checkpoints differ on the bulk of the samples
or only in the tail. The devkit's `compute_metrics` calls them on the same per-sample values as `RowMean`.
"""

from __future__ import annotations

import math

import numpy as np
from nuscenes.eval.prediction.metrics import Aggregator

TRIMMED_FRACTION = 0.01  # the share of the worst samples a trimmed mean leaves out


class RowMedian(Aggregator):
    """The median of each column of a [samples, k] array."""

    def __call__(self, array: np.ndarray, **kwargs) -> list[float]:
        return np.median(np.asarray(array, float), axis=0).tolist() if len(array) else []

    def serialize(self) -> dict:
        return {"name": self.name}

    @property
    def name(self) -> str:
        return "RowMedian"


class RowMeanWithoutWorst(Aggregator):
    """The mean of each column of a [samples, k] array without its ceil(fraction x samples) largest values
    (the worst samples of an error such as minADE_k)."""

    def __init__(self, fraction: float = TRIMMED_FRACTION) -> None:
        if not 0.0 <= fraction < 1.0:
            raise ValueError(f"fraction must be in [0, 1), got {fraction}")
        self.fraction = fraction

    def __call__(self, array: np.ndarray, **kwargs) -> list[float]:
        values = np.sort(np.asarray(array, float), axis=0)
        if not len(values):
            return []
        dropped = math.ceil(self.fraction * len(values))
        return values[: max(len(values) - dropped, 1)].mean(axis=0).tolist()

    def serialize(self) -> dict:
        return {"name": self.name}

    @property
    def name(self) -> str:
        return f"RowMeanWithoutWorst{self.fraction:g}"


ROBUST_AGGREGATORS: dict[str, Aggregator] = {a.name: a for a in (RowMedian(), RowMeanWithoutWorst())}
