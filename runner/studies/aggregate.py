"""Aggregating a study's rows: per-variant means, per-sample changes and relative changes against the factual
predictions, each with a bootstrap confidence interval over the samples (`runner.studies.bootstrap`: scipy's,
paired, BCa, seeded).

A variant's change, relative change and factual mean are taken over the samples where both the variant and
the factual prediction have the metric, and resampled in pairs (a variant and its factual sample are drawn
together).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from runner.results import RunStatus
from runner.studies.bootstrap import Interval, bootstrap_interval, mean_change, relative_change
from runner.studies.store import ResultRow

FACTUAL = "factual"

__all__ = ["FACTUAL", "Interval", "VariantStats", "aggregate"]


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

    def table(variant: str) -> tuple[np.ndarray, np.ndarray, int]:
        values = np.full((n, len(metrics)), np.nan)
        failed = 0
        for r in rows:
            if r.variant != variant:
                continue
            if r.status != RunStatus.OK:
                failed += 1
                continue
            values[index[r.sample]] = [np.nan if getattr(r, m) is None else getattr(r, m) for m in metrics]
        return values, np.isfinite(values), failed

    def interval(data: tuple[np.ndarray, ...], statistic: Callable) -> Interval:
        if len(data[0]) == 0:
            return Interval(math.nan, math.nan, math.nan)
        found = bootstrap_interval(data, statistic, confidence, resamples, seed)
        return found if math.isfinite(found.value) else Interval(math.nan, math.nan, math.nan)

    f_values, f_ok, f_failed = table(FACTUAL)

    def stats(
        variant: str, values: np.ndarray, ok: np.ndarray, failed: np.ndarray, paired: bool
    ) -> VariantStats:
        means = {m: interval((values[ok[:, j], j],), np.mean) for j, m in enumerate(metrics)}
        change, relative, factual = {}, {}, {}
        if paired:
            for j, m in enumerate(metrics):
                both = ok[:, j] & f_ok[:, j]
                pair = (f_values[both, j], values[both, j])
                change[m] = interval(pair, mean_change)
                relative[m] = interval(pair, relative_change)
                factual[m] = interval(pair[:1], np.mean)
        return VariantStats(variant, int(ok.any(1).sum()), failed, means, change, relative, factual)

    factual = stats(FACTUAL, f_values, f_ok, f_failed, paired=False)
    return factual, [stats(v, *table(v), paired=True) for v in variants]
