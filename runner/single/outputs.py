"""Writing a run's outputs: `<dir>/report.json`, `report.md` and one PNG per variant, all or nothing (a
temporary directory renamed into place)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from runner.output_folder import write_failure
from runner.results import RunResult
from runner.single.figures import variant_figures
from runner.single.report import dumps, report_json
from runner.single.report_text import markdown_summary


def write_outputs(result: RunResult, target: Path, figures: bool = True) -> tuple[dict, dict[str, str]]:
    """Write one run into `target` (replacing it); returns (the JSON report, {variant id: figure file})."""
    report = report_json(result)
    tmp = target.parent / f".{target.name}.tmp-{os.getpid()}"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        written = variant_figures(result, tmp) if figures else {}
        (tmp / "report.json").write_text(dumps(report))
        (tmp / "report.md").write_text(markdown_summary(result, written))
        shutil.rmtree(target, ignore_errors=True)
        os.replace(tmp, target)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise write_failure(exc, "the report", target) from None
    return report, written


def add_figures(result: RunResult, target: Path) -> dict[str, str]:
    """Draw a written run's figures into `target` and rewrite its report.md to show them (the report.json
    does not name figures, so it stays as written)."""
    tmp = target / f".figures.tmp-{os.getpid()}"
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        written = variant_figures(result, tmp)
        (tmp / "report.md").write_text(markdown_summary(result, written))
        for name in (*written.values(), "report.md"):
            os.replace(tmp / name, target / name)
    except OSError as exc:
        raise write_failure(exc, "the figures", target) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return written
