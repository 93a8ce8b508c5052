"""A study's text: the per-variant Markdown table, the terminal summaries and the Markdown report (its
figure: `xhgp.viz.study_view`; its CSV tables: `report_tables`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from runner.number_text import interval_text
from runner.studies.aggregate import Interval
from runner.studies.predictor_comparison import predictor_differences
from runner.studies.study import StudyResult, variant_labels

if TYPE_CHECKING:
    from dsl.study_file import StudySpec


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


def variant_titles(spec: StudySpec) -> dict[str, str]:
    """{study variant id: "scenario [variant label]"}."""
    return {vid: f"{name} [{label}]" for vid, (name, label, _) in variant_labels(spec).items()}


def predictors_summary(results: tuple[StudyResult, ...], differences: list, metric: str = "minADE_5") -> str:
    """A few lines for the terminal: B - A of `metric`'s change per variant (taken from `differences`,
    computed for `metric` alone when the study does not aggregate it)."""
    mine = [d for d in differences if d.metric == metric] or predictor_differences(results, (metric,))
    titles = variant_titles(results[0].spec)
    lines = []
    for d in mine:
        c = d.change_difference
        lines.append(
            f"{metric} change under {titles.get(d.variant, d.variant)}: {d.other} - {d.baseline} = "
            f"{c.value:+.3f} [{c.low:+.3f}, {c.high:+.3f}] ({d.samples} samples)"
        )
    return "\n".join(lines) + "\n"
