"""A study's outputs, written: per-variant tables (`report_tables`), the paper's figure (`xhgp.viz.study_view`),
the most affected samples' `cf run` reports (`most_affected`) and the Markdown report (`report_text`); with
several predictors, those per predictor and their paired differences (`runner.studies.predictor_comparison`)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from runner.output_folder import write_failure
from runner.studies.most_affected import AffectedRun
from runner.studies.predictor_comparison import comparison_markdown, predictor_differences
from runner.studies.report_tables import write_predictors_csv, write_tables
from runner.studies.report_text import study_markdown, variant_titles
from runner.studies.study import StudyResult, variant_labels
from xhgp.atomic_files import temporary_path, write_atomic


def write_figure(result: StudyResult, out: Path) -> Path | None:
    """Relative change of the figure metric against the sweep parameter, one line per scenario
    (`xhgp.viz.study_view`); None when no variant sweeps the figure's parameter."""
    from xhgp.viz.study_view import render_study_figure

    spec = result.spec
    param, metric = spec.figure_parameter, spec.figure_metric
    labels = variant_labels(spec)
    series: dict[str, list[tuple[float, float, float, float]]] = {}
    for v in result.variants:
        scenario, _, params = labels[v.variant]
        if param in params and isinstance(params[param], (int, float)) and metric in v.relative:
            i = v.relative[metric]
            series.setdefault(scenario, []).append((float(params[param]), i.value, i.low, i.high))
    if not series:
        return None
    title = (
        spec.figure_title
        or f"{spec.name}: {metric} against the factual scenes "
        f"({result.factual.samples} samples, {spec.confidence * 100:g} % intervals)"
    )
    path = out / f"{spec.name}-{metric}.png"
    tmp = temporary_path(path)
    try:
        render_study_figure(series, tmp, param, metric, title)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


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
        + comparison_markdown(differences, variant_titles(spec)),
    )
    csv_path = write_predictors_csv(differences, out / "predictors.csv")
    written["predictors"], written["predictors.csv"] = md, csv_path
    return written
