"""A whole study as one call, what `xhgp cf study` runs: the lock on the output folder, every predictor's
results (resumed from the store), their paired differences, the most affected pairs run again as scenarios,
and the reports written.

    from runner.studies.pipeline import study_and_reports
    done = study_and_reports("scenarios/studies/recall-demo.yaml", predictors=["xhgp-town", "physics:cv"])
    done.results[0].table, done.written["report"]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dsl.study_file import load_study
from runner.output_folder import FolderLock
from runner.studies.most_affected import run_most_affected
from runner.studies.predictor_comparison import predictor_differences
from runner.studies.report import study_folder, write_studies
from runner.studies.study import WRITE_EVERY_SAMPLES, StudyResult, run_study_all


@dataclass(frozen=True)
class StudyOutputs:
    """A study run and written: one result per predictor (in order), the paired differences of every other
    predictor against the first (empty with one), the folder, and the files written by name."""

    results: tuple[StudyResult, ...]
    differences: list
    out: Path
    written: dict[str, Path]


def study_and_reports(
    file: str | Path,
    out: Path | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    commit_every: int = WRITE_EVERY_SAMPLES,
    predictors: list[str] | None = None,
    export: bool = False,
    figures: bool = True,
) -> StudyOutputs:
    """Run (or resume) the study file with each predictor (SPECs as `--predictor`; default: the file's
    checkpoint, else the shipped one) and write its reports into `out` (default outputs/studies/<name>),
    holding the folder's lock throughout: another process working there is waited for and its stored rows
    are reused. `export` writes every variant as a scenario file; `figures` draws the report's figures."""
    out = Path(out) if out is not None else Path("outputs/studies") / load_study(file).name
    with FolderLock(out, "cf study"):
        results = run_study_all(
            file,
            out,
            workers,
            executor,
            address,
            progress=progress,
            commit_every=commit_every,
            predictors=predictors,
        )
        differences = predictor_differences(results) if len(results) > 1 else []
        affected = {r.key: run_most_affected(r, study_folder(results, r, out)) for r in results}
        written = write_studies(
            results, out, export=export, figures=figures, differences=differences, affected=affected
        )
    return StudyOutputs(results, differences, out, written)
