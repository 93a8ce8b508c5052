"""Bootstrap confidence intervals over a study's samples: `scipy.stats.bootstrap`, paired (the arrays of one
statistic are resampled together, sample by sample), vectorised, BCa, seeded. Where BCa cannot be computed
(a constant statistic, too few distinct values) the percentile interval stands in, and a statistic that
every resample gives alike has the point as its interval."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import special, stats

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
    """`statistic(*data, axis=-1)` and its interval; `data`: equally long 1-D arrays, one value per sample.

    For the study's statistics of means (`np.mean`, `mean_change`, `relative_change`) it is scipy's paired BCa
    computed as scipy computes it - the same resampled indices and bootstrap distribution, the same z0,
    quantiles and percentile fall-back - with the jackknife's leave-one-out means written out
    ((sum - x_i) / (n - 1)) instead of gathered, n times fewer operations: bounds equal to scipy's to
    about 1e-12 (tests/runner/studies/test_bootstrap.py). Any other statistic goes to `scipy.stats.bootstrap`."""
    point = float(statistic(*data, axis=-1))
    if len(data[0]) < 2 or not math.isfinite(point):
        return Interval(point, NAN, NAN)
    jackknife = _JACKKNIFE.get(statistic)
    if jackknife is None:
        return _scipy_interval(data, statistic, point, confidence, resamples, seed)
    index = _resampled_indices(seed, len(data[0]), resamples)
    distribution = statistic(*[d[..., index] for d in data], axis=-1)  # [resamples]
    alpha = (1 - confidence) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        levels = _bca_levels(point, distribution, jackknife(*data), alpha)
        for interval in (levels, np.asarray([alpha, 1 - alpha])):  # BCa, then the percentile interval
            low, high = stats.quantile(distribution, interval, axis=-1)
            if math.isfinite(low) and math.isfinite(high):
                return Interval(point, float(low), float(high))
    return Interval(point, point, point)  # every resample gives the same value


def _bca_levels(
    point: float, distribution: np.ndarray, leave_one_out: np.ndarray, alpha: float
) -> np.ndarray:
    """BCa's two quantile levels as scipy's `_bca_interval` computes them (Efron & Tibshirani 14.3, 15.4)."""
    b = distribution.shape[-1]
    below = np.count_nonzero(distribution < point) + np.count_nonzero(distribution <= point)
    z0 = special.ndtri(np.float64(below) / (2 * b))
    n = float(leave_one_out.shape[-1])
    u = (n - 1) * (np.mean(leave_one_out, axis=-1, keepdims=True) - leave_one_out)
    a_hat = 1 / 6 * (np.sum(u**3, axis=-1) / n**3) / (np.sum(u**2, axis=-1) / n**2) ** (3 / 2)
    z_alpha = float(special.ndtri(alpha))
    num1, num2 = z0 + z_alpha, z0 - z_alpha
    return np.stack(
        [special.ndtr(z0 + num1 / (1 - a_hat * num1)), special.ndtr(z0 + num2 / (1 - a_hat * num2))]
    )


def _scipy_interval(
    data: tuple[np.ndarray, ...],
    statistic: Callable[..., np.ndarray],
    point: float,
    confidence: float,
    resamples: int,
    seed: int,
) -> Interval:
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
    return Interval(point, point, point)


@functools.lru_cache(maxsize=2)
def _resampled_indices(seed: int, n: int, resamples: int) -> np.ndarray:
    """[resamples, n] the paired resamples' indices, drawn as scipy draws them (`rng_integers` of a fresh
    generator of `seed`); kept for the next interval of the same size (a study's intervals share a seed)."""
    index = np.random.default_rng(seed).integers(0, n, (resamples, n))
    index.setflags(write=False)
    return index


def _leave_one_out_means(x: np.ndarray) -> np.ndarray:
    """[n] the mean of x without each of its values."""
    return (np.sum(x) - x) / (len(x) - 1)


def mean_change(factual: np.ndarray, variant: np.ndarray, axis: int = -1) -> np.ndarray:
    """The mean per-sample change, variant - factual."""
    return np.mean(variant - factual, axis=axis)


def relative_change(factual: np.ndarray, variant: np.ndarray, axis: int = -1) -> np.ndarray:
    """mean(variant) / mean(factual) - 1 over the same samples (the paper's relative drop)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.mean(variant, axis=axis) / np.mean(factual, axis=axis) - 1.0


_JACKKNIFE: dict[Callable, Callable[..., np.ndarray]] = {  # leave-one-out values of the statistics of means
    np.mean: _leave_one_out_means,
    mean_change: lambda factual, variant: _leave_one_out_means(variant - factual),
    relative_change: lambda factual, variant: (
        _leave_one_out_means(variant) / _leave_one_out_means(factual) - 1.0
    ),
}
