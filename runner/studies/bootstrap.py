"""Bootstrap confidence intervals over a study's samples: `scipy.stats.bootstrap`, paired (the arrays of one
statistic are resampled together, sample by sample), vectorised, BCa, seeded. Where BCa cannot be computed
(a constant statistic, too few distinct values) the percentile interval stands in, and a statistic that
every resample gives alike has the point as its interval."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

NAN = float("nan")


@dataclass(frozen=True)
class Interval:
    """A statistic and its bootstrap interval (NaN when there is no sample)."""

    value: float
    low: float
    high: float


def bootstrap_interval(
    data: tuple[np.ndarray, ...],
    statistic: Callable[..., np.ndarray],
    confidence: float,
    resamples: int,
    seed: int,
) -> Interval:
    """`statistic(*data, axis=-1)` and its interval; `data`: equally long 1-D arrays, one value per sample."""
    point = float(statistic(*data, axis=-1))
    if len(data[0]) < 2 or not math.isfinite(point):
        return Interval(point, NAN, NAN)
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa on a degenerate distribution: fall back below
            result = stats.bootstrap(
                data,
                statistic,
                paired=True,
                vectorized=True,
                confidence_level=confidence,
                n_resamples=resamples,
                method=method,
                random_state=np.random.default_rng(seed),
            )
        low, high = result.confidence_interval
        if math.isfinite(low) and math.isfinite(high):
            return Interval(point, float(low), float(high))
    return Interval(point, point, point)  # every resample gives the same value


def mean_change(factual: np.ndarray, variant: np.ndarray, axis: int = -1) -> np.ndarray:
    """The mean per-sample change, variant - factual."""
    return np.mean(variant - factual, axis=axis)


def relative_change(factual: np.ndarray, variant: np.ndarray, axis: int = -1) -> np.ndarray:
    """mean(variant) / mean(factual) - 1 over the same samples (the paper's relative drop)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.mean(variant, axis=axis) / np.mean(factual, axis=axis) - 1.0
