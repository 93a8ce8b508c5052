"""A study's CSV tables, each written whole or not at all: variants.csv (a row per variant and metric),
changes.csv (a row per sample and variant) and, with several predictors, predictors.csv (their paired
differences)."""

from __future__ import annotations

import contextlib
import csv
import io
import math
from collections.abc import Iterator
from pathlib import Path

from runner.studies.aggregate import FACTUAL, Interval
from runner.studies.report_text import variant_table_markdown
from runner.studies.study import StudyResult, variant_labels
from xhgp.atomic_files import write_atomic


@contextlib.contextmanager
def _atomic_csv(path: Path) -> Iterator:
    """A csv.writer whose rows reach `path` whole, when the block ends without an error."""
    buffer = io.StringIO(newline="")
    yield csv.writer(buffer)
    write_atomic(path, buffer.getvalue())


def write_tables(result: StudyResult, out: Path) -> list[Path]:
    """variants.csv (a row per variant and metric), changes.csv (a row per sample and variant) and
    variants.md."""
    labels = variant_labels(result.spec)
    metrics = list(result.spec.aggregates)
    paths = [
        _write_variants_csv(result, out / "variants.csv", labels, metrics),
        _write_changes_csv(result, out / "changes.csv", labels, metrics),
    ]
    write_atomic(out / "variants.md", variant_table_markdown(result))
    return [*paths, out / "variants.md"]


def _write_variants_csv(result: StudyResult, variants_csv: Path, labels: dict, metrics: list[str]) -> Path:
    with _atomic_csv(variants_csv) as w:
        w.writerow(
            [
                "scenario",
                "variant",
                "label",
                "samples",
                "failed",
                "metric",
                "mean",
                "mean_low",
                "mean_high",
                "factual_same_samples",
                "change",
                "change_low",
                "change_high",
                "relative",
                "relative_low",
                "relative_high",
            ]
        )
        for stats in (result.factual, *result.variants):
            scenario, label, _ = labels.get(stats.variant, ("factual", "-", {}))
            for m in metrics:
                mean = stats.means[m]
                ch = stats.change.get(m, Interval(math.nan, math.nan, math.nan))
                rel = stats.relative.get(m, Interval(math.nan, math.nan, math.nan))
                same = stats.factual.get(m, mean)  # the factual row: its own mean
                w.writerow(
                    [
                        scenario,
                        stats.variant,
                        label,
                        stats.samples,
                        stats.failed,
                        m,
                        mean.value,
                        mean.low,
                        mean.high,
                        same.value,
                        ch.value,
                        ch.low,
                        ch.high,
                        rel.value,
                        rel.low,
                        rel.high,
                    ]
                )
    return variants_csv


def _write_changes_csv(result: StudyResult, changes_csv: Path, labels: dict, metrics: list[str]) -> Path:
    factual = {r.sample: r for r in result.rows if r.variant == FACTUAL}
    with _atomic_csv(changes_csv) as w:
        w.writerow(
            [
                "sample",
                "scenario",
                "variant",
                "label",
                "status",
                "error",
                *[f"{m}_factual" for m in metrics],
                *[f"{m}_change" for m in metrics],
            ]
        )
        for r in result.rows:
            if r.variant == FACTUAL:
                continue
            base = factual.get(r.sample)
            scenario, label, _ = labels.get(r.variant, ("?", "?", {}))
            fv = [getattr(base, m) if base else None for m in metrics]
            dv = [
                None if (a is None or getattr(r, m) is None) else getattr(r, m) - a
                for a, m in zip(fv, metrics, strict=True)
            ]
            w.writerow([r.sample, scenario, r.variant, label, r.status, r.error or "", *fv, *dv])
    return changes_csv


def write_predictors_csv(differences: list, csv_path: Path) -> Path:
    """predictors.csv: each other predictor's paired differences against the first, per variant and metric."""
    with _atomic_csv(csv_path) as w:
        w.writerow(
            [
                "variant",
                "metric",
                "baseline",
                "other",
                "samples",
                "change_baseline",
                "change_other",
                "change_difference",
                "change_difference_low",
                "change_difference_high",
                "relative_baseline",
                "relative_other",
                "relative_difference",
                "relative_difference_low",
                "relative_difference_high",
            ]
        )
        for d in differences:
            c, r = d.change_difference, d.relative_difference
            w.writerow(
                [
                    d.variant,
                    d.metric,
                    d.baseline,
                    d.other,
                    d.samples,
                    d.change_baseline,
                    d.change_other,
                    c.value,
                    c.low,
                    c.high,
                    d.relative_baseline,
                    d.relative_other,
                    r.value,
                    r.low,
                    r.high,
                ]
            )
    return csv_path
