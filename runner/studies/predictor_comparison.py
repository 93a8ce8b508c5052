"""Paired differences between predictors on the same samples of a study: "minADE_5 change under lanes 95 %:
B - A = -0.31 m [-0.35, -0.27]".

For a variant and a metric, each predictor's per-sample change (variant - factual) is taken on the samples
where every row involved (both predictors, factual and variant) went through; B - A is the mean of the
per-sample differences of those changes, and the relative changes mean(variant) / mean(factual) - 1 of the
two are compared the same way. Intervals: `scipy.stats.bootstrap` over samples, paired (one resampling of
the samples serves all four columns), BCa, seeded; percentile where BCa cannot be computed (a constant
difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from runner.number_text import interval_text, number_text
from runner.results import RunStatus
from runner.studies.aggregate import FACTUAL
from runner.studies.bootstrap import Interval, bootstrap_interval
from runner.studies.store import ResultRow
from runner.studies.study import StudyResult, bootstrap_seed

NAN = float("nan")


@dataclass(frozen=True)
class PredictorDifference:
    """B - A for one variant and metric: the mean per-sample change of each, their difference and the
    difference of their relative changes (fractions), over `samples` samples."""

    variant: str
    metric: str
    baseline: str  # A
    other: str  # B
    samples: int
    change_baseline: float
    change_other: float
    change_difference: Interval  # metric units (m, a rate)
    relative_baseline: float
    relative_other: float
    relative_difference: Interval  # fraction (0.01 = 1 percentage point)


def _values(rows: list[ResultRow], metric: str) -> dict[tuple[str, str], float]:
    out = {}
    for r in rows:
        value = getattr(r, metric, None)
        if r.status == RunStatus.OK and value is not None and math.isfinite(value):
            out[(r.sample, r.variant)] = float(value)
    return out


def _mean_difference(
    fa: np.ndarray, ca: np.ndarray, fb: np.ndarray, cb: np.ndarray, axis: int = -1
) -> np.ndarray:
    return np.mean((cb - fb) - (ca - fa), axis=axis)


def _relative(counterfactual: np.ndarray, factual: np.ndarray, axis: int = -1) -> np.ndarray:
    """mean(counterfactual) / mean(factual) - 1; NaN where the factual mean is 0 (a route change, say: its
    factual value is 0 by definition, so a relative change has no meaning)."""
    f = np.mean(factual, axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(f != 0, np.mean(counterfactual, axis=axis) / f - 1.0, np.nan)


def _relative_difference(
    fa: np.ndarray, ca: np.ndarray, fb: np.ndarray, cb: np.ndarray, axis: int = -1
) -> np.ndarray:
    return _relative(cb, fb, axis) - _relative(ca, fa, axis)


def compare_predictors(
    rows: dict[str, list[ResultRow]],
    variants: list[str],
    metrics: tuple[str, ...],
    resamples: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> list[PredictorDifference]:
    """Every other predictor against the first of `rows` ({predictor name: its study rows}), per variant and
    metric."""
    names = list(rows)
    baseline, others = names[0], names[1:]
    values = {n: {m: _values(rows[n], m) for m in metrics} for n in names}
    out = []
    for other in others:
        for variant in variants:
            for metric in metrics:
                a, b = values[baseline][metric], values[other][metric]
                samples = sorted(
                    s
                    for (s, v) in a
                    if v == variant and (s, FACTUAL) in a and (s, variant) in b and (s, FACTUAL) in b
                )
                fa, ca, fb, cb = (
                    np.array([table[(s, key)] for s in samples], dtype=np.float64)
                    for table, key in ((a, FACTUAL), (a, variant), (b, FACTUAL), (b, variant))
                )
                if not samples:
                    empty = Interval(NAN, NAN, NAN)
                    out.append(
                        PredictorDifference(
                            variant, metric, baseline, other, 0, NAN, NAN, empty, NAN, NAN, empty
                        )
                    )
                    continue
                data = (fa, ca, fb, cb)
                change = bootstrap_interval(data, _mean_difference, confidence, resamples, seed)
                relative = bootstrap_interval(data, _relative_difference, confidence, resamples, seed)
                rel_a, rel_b = _relative(ca, fa), _relative(cb, fb)
                out.append(
                    PredictorDifference(
                        variant,
                        metric,
                        baseline,
                        other,
                        len(samples),
                        float((ca - fa).mean()),
                        float((cb - fb).mean()),
                        change,
                        float(rel_a),
                        float(rel_b),
                        relative,
                    )
                )
    return out


def _percent(fraction: float) -> str:
    text = number_text(fraction * 100, 1, signed=True)
    return text if text == "-" else f"{text} %"


def comparison_markdown(differences: list[PredictorDifference], labels: dict[str, str] | None = None) -> str:
    """One table per other predictor: per variant and metric, each predictor's change and B - A."""
    labels = labels or {}
    out = []
    for other in dict.fromkeys(d.other for d in differences):
        mine = [d for d in differences if d.other == other]
        a = mine[0].baseline
        out += [
            f"### {other} - {a} (paired over the same samples, 95 % bootstrap intervals, BCa)",
            "",
            f"| variant | metric | samples | change {a} | change {other} | B - A | relative {a} | relative {other} | B - A (points) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for d in mine:
            out.append(
                f"| {labels.get(d.variant, d.variant)} | {d.metric} | {d.samples} | {d.change_baseline:+.3f} | "
                f"{d.change_other:+.3f} | {interval_text(d.change_difference, signed=True)} | {_percent(d.relative_baseline)} | "
                f"{_percent(d.relative_other)} | {interval_text(d.relative_difference, 100, 1, signed=True)} |"
            )
        out.append("")
    return "\n".join(out)


def predictor_differences(results: tuple[StudyResult, ...], metrics: tuple[str, ...] | None = None) -> list:
    """Every other predictor's paired differences against the first (`runner.studies.predictor_comparison`), per
    variant and metric (default: the study's aggregates)."""
    spec = results[0].spec
    return compare_predictors(
        {r.predictor.name: list(r.rows) for r in results},
        [vid for vid, _ in spec.variants],
        metrics or spec.aggregates,
        spec.resamples,
        spec.confidence,
        bootstrap_seed(spec),
    )
