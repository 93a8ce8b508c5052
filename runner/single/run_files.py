"""`run_files`: scenario files -> reports, figures, golden comparisons and an exit status (`xhgp cf run`,
`xhgp demo`).

Every file is compiled and run before anything is written, so a bad file stops everything with nothing
written. With one predictor each file's outputs go to `OUT/<scenario>/`; with several, to
`OUT/<scenario>/<predictor>/`, with a figure per variant of every predictor's counterfactual modes side by
side in `OUT/<scenario>/`, and the expectation x predictor matrix in `OUT/matrix.md` and `matrix.json`.
Goldens are per (scenario, predictor) (`runner.single.golden.golden_path`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

from runner.output_folder import check_writable
from runner.results import RunResult, RunStatus
from runner.single.golden import check_golden, write_golden
from runner.single.matrix import expectation_matrix, matrix_json, matrix_markdown, matrix_text
from runner.single.outputs import write_outputs
from runner.single.report_text import markdown_summary, predictor_label, text_summary
from runner.single.run import Runner
from xhgp.errors import UserError
from xhgp.finite_json import strict_dumps, with_reasons
from xhgp.problems import ScenarioError

if TYPE_CHECKING:
    from dsl.compiler import SceneProvider


def run_files(
    files: list[Path],
    out: Path,
    runner: Runner | None = None,
    provider: SceneProvider | None = None,
    fmt: str = "text",
    figures: bool = True,
    golden: Path | None = None,
    update: bool = False,
    quiet: bool = False,
    written_to: list | None = None,
) -> int:
    """Run every file with every predictor of `runner` (the shipped checkpoint when None), then write the
    outputs; returns 0 when every expectation of every predictor holds (declared known failures included),
    1 when one fails, a variant fails or a golden differs. `written_to` gets (RunResult, folder) of every
    report written."""
    out = Path(out)
    check_writable(out, "the reports")
    if golden is not None and update:
        check_writable(golden, "the goldens")
    own = runner is None
    runner = runner or Runner.from_checkpoint(provider=provider)
    try:
        return _run_and_write(files, out, runner, fmt, figures, golden, update, quiet, written_to)
    finally:
        if own:
            runner.close()


def _run_and_write(
    files: list[Path],
    out: Path,
    runner: Runner,
    fmt: str,
    figures: bool,
    golden: Path | None,
    update: bool,
    quiet: bool,
    written_to: list | None,
) -> int:
    per_file: list[tuple[RunResult, ...]] = []
    problems = []
    for path in files:
        try:
            per_file.append(runner.run_all(path))
        except ScenarioError as exc:
            problems.append(str(exc))
    if problems:
        print("\n".join(problems), file=sys.stderr)
        raise UserError(
            f"{len(problems)} of {len(files)} file(s) have errors (listed above); nothing was written"
        )
    several = len(runner.predictors) > 1
    status, reports, used = 0, [], set()
    for results in per_file:
        first = results[0]
        name = first.name if first.name not in used else f"{first.name}-{Path(first.file).stem}"
        used.add(name)
        for result in results:
            target = out / name / predictor_label(result) if several else out / name
            report, written = write_outputs(result, target, figures)
            if written_to is not None:
                written_to.append((result, target))
            reports.append(report)
            status = max(status, _golden(golden, update, report, result))
            if not result.passed:
                status = 1
            _print_one(result, report, target, written, fmt, quiet)
        if several and figures:
            _comparison_figures(results, out / name)
    if several:
        names, rows = expectation_matrix(per_file)
        (out / "matrix.md").write_text(matrix_markdown(names, rows))
        (out / "matrix.json").write_text(
            strict_dumps(with_reasons(matrix_json(names, rows)), indent=1, sort_keys=True) + "\n"
        )
        if fmt == "text":
            print("\n" + matrix_text(names, rows) + f"wrote {out / 'matrix.md'} and matrix.json")
    if fmt == "json":
        safe = [with_reasons(r) for r in reports]
        print(strict_dumps(safe[0] if len(safe) == 1 else safe, indent=1, sort_keys=True))
    elif fmt == "md":
        for results in per_file:
            for result in results:
                print(markdown_summary(result))
    return status


def _golden(golden: Path | None, update: bool, report: dict, result: RunResult) -> int:
    if golden is None:
        return 0
    if update:
        print(f"wrote golden {write_golden(golden, report)}")
        return 0
    problems = check_golden(golden, report, result.file)
    for p in problems:
        print(f"golden: {p}", file=sys.stderr)
    return 1 if problems else 0


def _print_one(result: RunResult, report: dict, target: Path, written: dict, fmt: str, quiet: bool) -> None:
    if quiet:
        counts = report["expectation_counts"]
        summary = ", ".join(f"{n} {s}" for s, n in counts.items() if n) or "no expectations"
        print(f"{result.file} [{predictor_label(result)}]: {report['outcome']} ({summary}) -> {target}")
    elif fmt == "text":
        print(text_summary(result), end="")
        print(f"  wrote {target}/report.json, report.md and {len(written)} figure(s)")


def _comparison_figures(results: tuple[RunResult, ...], folder: Path) -> None:
    """`<scenario>-<variant>-predictors.png`: every predictor's counterfactual modes of one variant."""
    from xhgp.viz.predictor_comparison_view import render_predictor_comparison

    first = results[0]
    for i, v in enumerate(first.variants):
        if v.status != RunStatus.OK or v.scene is None:
            continue
        panels = []
        for r in results:
            other = r.variants[i]
            if other.status == RunStatus.OK:
                factual = r.sample(other.token).factual
                panels.append(
                    (predictor_label(r), factual.modes, other.summary.modes, other.summary.probabilities)
                )
        truth = v.ground_truth.truth if v.ground_truth is not None else None
        simulated = truth.future if truth is not None and truth.source == "simulated" else None
        render_predictor_comparison(
            folder / f"{first.name}-{v.id}-predictors.png",
            v.factual_scene,
            v.scene,
            panels,
            v.edited_agents,
            f"{first.name} [{v.label}]\n" + "\n".join(v.provenance),
            simulated,
        )
