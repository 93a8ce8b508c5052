"""A study's outputs: per-variant tables (Markdown and CSV), per-sample changes (CSV), the paper's figure
(relative change of a metric per sweep value, one line per scenario, with its intervals), the most affected
samples as runnable scenario files with their `cf run` reports and figures, and the Markdown report; with
several predictors, those per predictor and their paired differences (`runner.studies.predictor_comparison`)."""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
import yaml

from runner.number_text import interval_text
from runner.output_folder import write_failure
from runner.studies.aggregate import FACTUAL, Interval
from runner.studies.predictor_comparison import compare_predictors, comparison_markdown
from runner.studies.study import StudyResult, bootstrap_seed, most_affected, variant_labels
from xhgp.atomic_files import temporary_path, write_atomic

if TYPE_CHECKING:
    from dsl.study_file import StudySpec
    from runner.results import RunResult


TABLE_METRICS = ("minADE_5", "minADE_10", "MissRate_5", "MissRate_10", "OffRoadRate", "bc_loss")
SHIFT_METRICS = ("mean_speed_6s", "route_change", "mass_moved")


def _fmt(i: Interval, percent: bool = False) -> str:
    return interval_text(i, 100.0, 1, " %", signed=True) if percent else interval_text(i)


def _metrics(result: StudyResult, wanted: tuple[str, ...]) -> list[str]:
    return [m for m in wanted if m in result.spec.aggregates]


def variant_table_markdown(result: StudyResult) -> str:
    labels = variant_labels(result.spec)
    metrics = _metrics(result, TABLE_METRICS)
    level = f"{result.spec.confidence * 100:g} %"
    lines = [
        f"Means over the samples with {level} bootstrap intervals; under each variant's mean, the factual "
        "mean over the same samples (a variant that did not compile on a sample leaves it out) and the "
        "relative change = mean(variant) / mean(factual) - 1.",
        "",
        "| scenario | variant | samples | failed | " + " | ".join(metrics) + " |",
        "|---|---|---|---|" + "---|" * len(metrics),
    ]
    f = result.factual
    lines.append(
        f"| factual | - | {f.samples} | {f.failed} | " + " | ".join(_fmt(f.means[m]) for m in metrics) + " |"
    )
    for v in result.variants:
        scenario, label, _ = labels[v.variant]
        cells = [
            f"{_fmt(v.means[m])}<br>factual {_fmt(v.factual[m])}<br>{_fmt(v.relative[m], True)}"
            for m in metrics
        ]
        lines.append(f"| {scenario} | {label} | {v.samples} | {v.failed} | " + " | ".join(cells) + " |")
    shifts = _metrics(result, SHIFT_METRICS)
    if shifts:
        lines += [
            "",
            "Per-sample changes (variant - factual), means with intervals:",
            "",
            "| scenario | variant | " + " | ".join(shifts) + " |",
            "|---|---|" + "---|" * len(shifts),
        ]
        for v in result.variants:
            scenario, label, _ = labels[v.variant]
            lines.append(f"| {scenario} | {label} | " + " | ".join(_fmt(v.change[m]) for m in shifts) + " |")
    return "\n".join(lines) + "\n"


def compact_summary(result: StudyResult, metrics: tuple[str, ...] = ("minADE_5", "MissRate_10")) -> str:
    """A few columns for the terminal: each variant's mean and relative change, and its failures."""
    labels = variant_labels(result.spec)
    shown = _metrics(result, metrics)
    head = f"{'scenario':12s} {'variant':18s} " + " ".join(f"{m:>30s}" for m in shown) + "  failed"
    lines = [head]
    f = result.factual
    lines.append(
        f"{'factual':12s} {'-':18s} " + " ".join(f"{f.means[m].value:30.3f}" for m in shown) + f"  {f.failed}"
    )
    for v in result.variants:
        scenario, label, _ = labels[v.variant]
        cells = [f"{v.means[m].value:.3f} ({_fmt(v.relative[m], True)})" for m in shown]
        lines.append(
            f"{scenario[:12]:12s} {label[:18]:18s} " + " ".join(f"{c:>30s}" for c in cells) + f"  {v.failed}"
        )
    return "\n".join(lines) + "\n"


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


def write_figure(result: StudyResult, out: Path) -> Path | None:
    """Relative change of the figure metric against the sweep parameter, one line per scenario."""
    spec = result.spec
    param, metric = spec.figure_parameter, spec.figure_metric
    labels = variant_labels(spec)
    series: dict[str, list[tuple[float, Interval]]] = {}
    for v in result.variants:
        scenario, _, params = labels[v.variant]
        if param in params and isinstance(params[param], (int, float)) and metric in v.relative:
            series.setdefault(scenario, []).append((float(params[param]), v.relative[metric]))
    if not series:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    for scenario, points in series.items():
        points.sort()
        x = np.array([p for p, _ in points])
        y = np.array([i.value for _, i in points]) * 100
        low = y - np.array([i.low for _, i in points]) * 100
        high = np.array([i.high for _, i in points]) * 100 - y
        scale = 100.0 if np.all(x <= 1.0) else 1.0
        ax.errorbar(
            x * scale,
            y,
            yerr=[np.nan_to_num(low), np.nan_to_num(high)],
            marker="o",
            capsize=3,
            label=scenario,
        )
    ax.axhline(0.0, color="#999999", lw=0.8)
    ax.set_xlabel(f"{param}" + (" (%)" if all(p <= 1.0 for pts in series.values() for p, _ in pts) else ""))
    ax.set_ylabel(f"relative change of {metric} (%)")
    ax.set_title(
        spec.figure_title
        or f"{spec.name}: {metric} against the factual scenes "
        f"({result.factual.samples} samples, {spec.confidence * 100:g} % intervals)",
        fontsize=9,
    )
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / f"{spec.name}-{metric}.png"
    tmp = temporary_path(path)
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return path


def affected_scenarios(result: StudyResult, out: Path) -> list[Path]:
    """The most affected (sample, variant) pairs as scenario files (the variant's edits on that sample)."""
    spec = result.spec
    by_id = dict(spec.variants)
    paths = []
    directory = out / "most-affected"
    directory.mkdir(parents=True, exist_ok=True)
    for k, (sample, vid, change) in enumerate(most_affected(result, spec.figure_metric, spec.most_affected)):
        data = dict(by_id[vid].source.data)
        data.pop("extends", None)
        scene = {"token": sample}
        if spec.dataroot:
            scene["dataroot"] = spec.dataroot
        if spec.version:
            scene["version"] = spec.version
        doc = {
            "version": 1,
            "name": f"{spec.name}-{k + 1}",
            "description": f"{vid} on {sample}: {spec.figure_metric} changed by {change:+.3f}",
            "scene": scene,
            "model_seed": spec.model_seed,
            **{
                key: v
                for key, v in data.items()
                if key not in ("version", "name", "description", "scene", "model_seed", "expect")
            },
        }
        path = directory / f"{k + 1:02d}-{sample[:8]}.yaml"
        write_atomic(
            path,
            "# written by xhgp cf study: run it with xhgp cf run\n" + yaml.safe_dump(doc, sort_keys=False),
        )
        paths.append(path)
    return paths


def study_markdown(result: StudyResult, figure: Path | None, affected: list[tuple[Path, str | None]]) -> str:
    spec = result.spec
    failed = result.failed_rows
    lines = [
        f"# Study {spec.name}",
        "",
        spec.description,
        "",
        f"- samples: {len(result.tokens)} of split `{spec.samples.split}` ({result.evaluated} evaluated now, "
        f"{result.reused} from the store `{result.store.name}`); study key `{result.key}`",
        "- scenarios: " + ", ".join(f"{s.name} ({len(s.variants)} variants)" for s in spec.scenarios),
        f"- failed (sample, variant) pairs: {len(failed)}",
        "",
    ]
    damage = result.integrity.lines()
    if damage:
        lines += ["## Store integrity", "", *[f"- {line}" for line in damage], ""]
    if failed:
        reasons: dict[str, int] = {}
        for r in failed:
            reasons[r.error or "?"] = reasons.get(r.error or "?", 0) + 1
        lines += [
            f"  - {n} x {why[:160]}" for why, n in sorted(reasons.items(), key=lambda kv: -kv[1])[:10]
        ] + [""]
    lines += ["## Per variant", "", variant_table_markdown(result)]
    if figure is not None:
        lines += ["## Figure", "", f"![{figure.name}]({figure.name})", ""]
    if affected:
        lines += [f"## The {len(affected)} most affected samples (by the change of {spec.figure_metric})", ""]
        for path, report_dir in affected:
            lines.append(
                f"- `{path.relative_to(path.parents[1])}`"
                + (f": [report]({report_dir}/report.md)" if report_dir else "")
            )
        lines.append("")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True, eq=False)
class AffectedRun:
    """One of a study's most affected (sample, variant) pairs, run as a scenario file: `path` (written under
    `most-affected/`) and its `cf run` result."""

    path: Path
    run: RunResult


def run_most_affected(result: StudyResult, out: Path) -> tuple[AffectedRun, ...]:
    """Write the most affected pairs of `result` as scenario files under `out/most-affected/` and run each
    with the study's predictor (the report links their outputs; `write_study` writes them)."""
    from runner.single.run import Runner

    paths = affected_scenarios(result, out)
    if not paths:
        return ()
    runner = Runner.from_specs(
        [result.predictor_spec], result.spec.samples_per_prediction, seed=result.spec.model_seed
    )
    try:
        return tuple(AffectedRun(path, runner.run(path)) for path in paths)
    finally:
        runner.close()


def write_study(
    result: StudyResult,
    out: Path,
    export: bool = False,
    figures: bool = True,
    affected: Sequence[AffectedRun] = (),
) -> dict[str, Path]:
    """Every output of a study into `out` (next to its store), with the reports of its most affected pairs
    already run (`run_most_affected`); returns the paths by kind. It writes only: it runs no model."""
    from runner.single.outputs import write_outputs
    from runner.studies.store import ResultStore

    out.mkdir(parents=True, exist_ok=True)
    written = {p.name: p for p in write_tables(result, out)}
    figure = write_figure(result, out) if figures else None
    if figure:
        written["figure"] = figure
    for a in affected:
        write_outputs(a.run, a.path.parent / a.path.stem, figures)
    report = out / "report.md"
    links = [(a.path, f"{a.path.parent.name}/{a.path.stem}") for a in affected]  # relative to report.md
    write_atomic(report, study_markdown(result, figure, links))
    written["report"] = report
    if export:
        store = ResultStore(result.store)
        for p in store.export(result.key, out / "export"):
            written[p.name] = p
        store.close()
    return written


def study_folder(results: Sequence[StudyResult], result: StudyResult, out: Path) -> Path:
    """Where one predictor's outputs go: `out` itself for a study of one predictor, else `out/<predictor>/`."""
    return out if len(results) == 1 else out / result.predictor.name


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


def _variant_titles(spec: StudySpec) -> dict[str, str]:
    """{study variant id: "scenario [variant label]"}."""
    return {vid: f"{name} [{label}]" for vid, (name, label, _) in variant_labels(spec).items()}


def write_studies(
    results: tuple[StudyResult, ...],
    out: Path,
    export: bool = False,
    figures: bool = True,
    differences: list | None = None,
    affected: dict[str, Sequence[AffectedRun]] | None = None,
) -> dict[str, Path]:
    """`affected`: the most affected pairs' runs by study key (`run_most_affected`). One predictor:
    `write_study` into `out`. Several: each predictor's outputs into `out/<predictor>/`,
    and the paired differences of every other predictor against the first (`predictor_differences`, unless
    given) in `out/predictors.md` and `predictors.csv`. Every file is written whole or not at all; an I/O
    error (a full disk) is one UserError (the rows stay in the store: running again only writes)."""
    try:
        return _write_studies(results, out, export, figures, differences, affected or {})
    except OSError as exc:
        raise write_failure(exc, "the study's report", out) from None


def _write_studies(
    results: tuple[StudyResult, ...],
    out: Path,
    export: bool,
    figures: bool,
    differences: list | None,
    affected: dict[str, Sequence[AffectedRun]],
) -> dict[str, Path]:
    if len(results) == 1:
        return write_study(results[0], out, export, figures, affected.get(results[0].key, ()))
    written = {}
    for r in results:
        folder = study_folder(results, r, out)
        for kind, path in write_study(r, folder, export, figures, affected.get(r.key, ())).items():
            written[f"{r.predictor.name}/{kind}"] = path
    spec = results[0].spec
    differences = differences if differences is not None else predictor_differences(results)
    md = out / "predictors.md"
    write_atomic(
        md,
        f"# Study {spec.name}: predictors compared\n\n"
        + "".join(
            f"- {r.predictor.name}: {r.predictor.kind}, {r.predictor.identity} (study key `{r.key}`)\n"
            for r in results
        )
        + "\n"
        + comparison_markdown(differences, _variant_titles(spec)),
    )
    csv_path = out / "predictors.csv"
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
    written["predictors"], written["predictors.csv"] = md, csv_path
    return written


def predictors_summary(results: tuple[StudyResult, ...], differences: list, metric: str = "minADE_5") -> str:
    """A few lines for the terminal: B - A of `metric`'s change per variant (taken from `differences`,
    computed for `metric` alone when the study does not aggregate it)."""
    mine = [d for d in differences if d.metric == metric] or predictor_differences(results, (metric,))
    titles = _variant_titles(results[0].spec)
    lines = []
    for d in mine:
        c = d.change_difference
        lines.append(
            f"{metric} change under {titles.get(d.variant, d.variant)}: {d.other} - {d.baseline} = "
            f"{c.value:+.3f} [{c.low:+.3f}, {c.high:+.3f}] ({d.samples} samples)"
        )
    return "\n".join(lines) + "\n"
