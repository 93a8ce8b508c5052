"""Aggregating a study's rows: per-variant means, per-sample changes and relative changes against the factual
predictions, each with a percentile bootstrap confidence interval over the samples.

The bootstrap resamples samples (not rows): one seeded matrix of multinomial weights [B, n] serves every
variant and metric, so the intervals are paired (a variant and its factual sample are resampled together)
and the whole study costs one matrix product per variant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runner.store import ResultRow

FACTUAL = "factual"


@dataclass(frozen=True)
class Interval:
    """A statistic and its bootstrap interval (NaN when there is no sample)."""

    value: float
    low: float
    high: float


@dataclass(frozen=True)
class VariantStats:
    """One variant over the study's samples: `means` of each metric; `factual`, the factual predictions'
    mean over the same samples (those where both have the metric: what `relative` divides by); `change`, the
    mean per-sample change (variant - factual); `relative`, mean(variant) / mean(factual) - 1 over the same
    samples (the paper's relative drop); counts of samples that went through and that failed. The factual
    row itself (`aggregate`'s first result) has empty `factual`, `change` and `relative`."""

    variant: str
    samples: int
    failed: int
    means: dict[str, Interval]
    change: dict[str, Interval]
    relative: dict[str, Interval]
    factual: dict[str, Interval]


def bootstrap_weights(n: int, resamples: int, seed: int) -> np.ndarray:
    """[resamples, n] float64 multinomial counts: row b says how often each sample is drawn in resample b."""
    rng = np.random.default_rng(seed)
    return (
        rng.multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(np.float64)
        if n
        else np.zeros((resamples, 0))
    )


def _interval(point: float, draws: np.ndarray, confidence: float) -> Interval:
    draws = draws[np.isfinite(draws)]
    if not np.isfinite(point) or len(draws) == 0:
        return Interval(float(point), float("nan"), float("nan"))
    tail = (1.0 - confidence) / 2.0 * 100.0
    low, high = np.percentile(draws, [tail, 100.0 - tail])
    return Interval(float(point), float(low), float(high))


def aggregate(
    rows: list[ResultRow],
    variants: list[str],
    metrics: tuple[str, ...],
    resamples: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[VariantStats, list[VariantStats]]:
    """(the factual predictions' statistics, one VariantStats per variant in `variants` order)."""
    samples = sorted({r.sample for r in rows})
    index = {s: i for i, s in enumerate(samples)}
    n = len(samples)
    weights = bootstrap_weights(n, resamples, seed)

    def table(variant: str) -> tuple[np.ndarray, np.ndarray, int]:
        values = np.full((n, len(metrics)), np.nan)
        failed = 0
        for r in rows:
            if r.variant != variant:
                continue
            if r.status != "ok":
                failed += 1
                continue
            values[index[r.sample]] = [np.nan if getattr(r, m) is None else getattr(r, m) for m in metrics]
        return values, np.isfinite(values), failed

    f_values, f_ok, f_failed = table(FACTUAL)

    def mean_draws(values: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point means [M], bootstrap means [B, M]) over the samples where `ok`."""
        x = np.where(ok, values, 0.0)
        count = ok.sum(0)
        point = np.where(count > 0, x.sum(0) / np.maximum(count, 1), np.nan)
        w_count = weights @ ok.astype(np.float64)
        draws = np.where(w_count > 0, (weights @ x) / np.maximum(w_count, 1e-12), np.nan)
        return point, draws

    def stats(variant: str, values, ok, failed, paired: bool) -> VariantStats:
        point, draws = mean_draws(values, ok)
        means = {m: _interval(point[j], draws[:, j], confidence) for j, m in enumerate(metrics)}
        change, relative, factual = {}, {}, {}
        if paired:
            both = ok & f_ok
            d_point, d_draws = mean_draws(values - np.where(f_ok, f_values, 0.0), both)
            v_point, v_draws = mean_draws(values, both)
            b_point, b_draws = mean_draws(f_values, both)
            with np.errstate(divide="ignore", invalid="ignore"):
                r_point = v_point / b_point - 1.0
                r_draws = v_draws / b_draws - 1.0
            for j, m in enumerate(metrics):
                change[m] = _interval(d_point[j], d_draws[:, j], confidence)
                relative[m] = _interval(r_point[j] if b_point[j] != 0 else np.nan, r_draws[:, j], confidence)
                factual[m] = _interval(b_point[j], b_draws[:, j], confidence)
        return VariantStats(variant, int(ok.any(1).sum()), failed, means, change, relative, factual)

    factual = stats(FACTUAL, f_values, f_ok, f_failed, paired=False)
    return factual, [stats(v, *table(v), paired=True) for v in variants]
