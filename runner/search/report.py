"""A search's report: JSON (schema `runner/schema/search-report-1.schema.json`), Markdown with the error table
per predictor, the figure (`xhgp.viz.search_view`), and each failure as a scenario file under
`OUT/failures/`. Written whole or not at all."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from runner.search.search import Evaluation, SearchFile, SearchOutcome
from xhgp.atomic_files import write_atomic
from xhgp.finite_json import strict_dumps, with_reasons

REPORT_FORMAT = "xhgp-search-1"
SCHEMA_PATH = Path(__file__).resolve().parents[1] / "schema" / "search-report-1.schema.json"
TABLE_ROWS = 20  # evaluations listed per predictor in the Markdown (all of them are in the JSON)


@dataclass(frozen=True)
class SearchSettings:
    """What the search was asked: its question ("find" or "boundary"), sampler, budget, seed, objective,
    and for a boundary the parameter and tolerance."""

    question: str
    sampler: str | None
    budget: int | None
    seed: int
    objective: str | None
    axis: str | None = None
    tolerance: float | None = None


def _evaluation(e: Evaluation) -> dict:
    return {
        "params": e.params,
        "margin": e.margin,
        "margin_unit": e.unit,
        "status": "error" if e.margin is None else ("failed" if e.failed else "holds"),
        "deciding": e.deciding,
        "statuses": e.statuses,
        "margins": e.margins,
        "variant": e.variant,
        "error": e.error,
    }


def write_failures(file: SearchFile, outcome: SearchOutcome, folder: Path) -> list[Path]:
    """Each failure (smallest margin first) as a scenario file with its parameters fixed."""
    stem = file.source.data.get("name") or file.path.stem
    written = []
    for k, e in enumerate(outcome.failures, start=1):
        note = (
            f"found by xhgp cf search on {file.path.name} for {outcome.predictor}: {e.deciding} fails, margin "
            f"{e.margin:.3g} ({e.unit}); `xhgp cf run` of this file gives the same numbers"
        )
        written.append(file.write([e.params], folder / f"{stem}-{outcome.predictor}-{k:03d}.yaml", note))
    return written


def report_json(
    file: SearchFile, settings: SearchSettings, outcomes: list[SearchOutcome], failures: dict
) -> dict:
    return {
        "format": REPORT_FORMAT,
        "file": file.path.name,
        "scenario": file.source.data.get("name"),
        "question": settings.question,
        "sampler": settings.sampler,
        "budget": settings.budget,
        "seed": settings.seed,
        "objective": settings.objective,
        "space": [
            {
                "name": a.name,
                "kind": a.kind,
                "low": a.low,
                "high": a.high,
                "step": a.step,
                "choices": list(a.choices),
            }
            for a in file.axes
        ],
        "predictors": [
            {
                "name": o.predictor,
                "evaluations": [_evaluation(e) for e in o.evaluations],
                "failures": [str(p.name) for p in failures[o.predictor]],
                "boundary": None
                if o.boundary_axis is None
                else {
                    "parameter": o.boundary_axis,
                    "low": None if o.boundary is None else o.boundary[0],
                    "high": None if o.boundary is None else o.boundary[1],
                    "tolerance": settings.tolerance,
                },
            }
            for o in outcomes
        ],
    }


def report_markdown(report: dict) -> str:
    lines = [f"# Search: {report['scenario'] or report['file']}", ""]
    asked = (
        f"sampler {report['sampler']}, budget {report['budget']}, seed {report['seed']}"
        if report["question"] == "find"
        else "boundary by bisection"
    )
    lines += [
        f"{report['question']}: {asked}; objective: {report['objective'] or 'the smallest margin of the plain expectations'}"
        " (in noise floors where the quantity has a noise floor, else in its units; negative fails).",
        "",
    ]
    names = [a["name"] for a in report["space"]]
    for p in report["predictors"]:
        lines += [f"## {p['name']}", ""]
        b = p["boundary"]
        if b is not None:
            where = (
                f"between {b['low']:.4g} and {b['high']:.4g} (tolerance {b['tolerance']:g})"
                if b["low"] is not None
                else "no flip within the bounds"
            )
            lines += [f"Boundary along {b['parameter']}: {where}.", ""]
        failing = sum(e["status"] == "failed" for e in p["evaluations"])
        lines += [
            f"{failing} of {len(p['evaluations'])} evaluations fail; failure files: {len(p['failures'])}.",
            "",
        ]
        lines += ["| " + " | ".join([*names, "margin", "status", "deciding expectation"]) + " |"]
        lines += ["|" + "---|" * (len(names) + 3)]
        ranked = sorted(p["evaluations"], key=lambda e: (e["margin"] is None, e["margin"] or 0.0))
        for e in ranked[:TABLE_ROWS]:
            values = [
                f"{e['params'][n]:.4g}" if isinstance(e["params"][n], float) else str(e["params"][n])
                for n in names
            ]
            m = (
                "-"
                if e["margin"] is None
                else f"{e['margin']:.3g}" + ("" if e["margin_unit"] == "noise floors" else " *")
            )
            lines += ["| " + " | ".join([*values, m, e["status"], e["deciding"] or "-"]) + " |"]
        lines += [""]
    if any(e["margin_unit"] != "noise floors" for p in report["predictors"] for e in p["evaluations"]):
        lines += ["\\* in the quantity's units (its noise floor was 0), not in noise floors."]
    return "\n".join(lines)


def write_search_report(
    file: SearchFile, settings: SearchSettings, outcomes: list[SearchOutcome], out: Path, figures: bool = True
) -> tuple[dict[str, Path], dict[str, list[Path]]]:
    """report.json, report.md, search.png and the failure files under `out`: (the report files by kind, each
    predictor's failure files)."""
    failures = {o.predictor: write_failures(file, o, out / "failures") for o in outcomes}
    report = report_json(file, settings, outcomes, failures)
    written = {"report": out / "report.json", "markdown": out / "report.md"}
    write_atomic(written["report"], strict_dumps(with_reasons(report), indent=1, sort_keys=True))
    write_atomic(written["markdown"], report_markdown(report))
    if figures:
        from xhgp.viz.search_view import SearchPoints, render_search

        points = []
        for o in outcomes:
            values = {}
            for a in file.axes:
                raw = [e.params[a.name] for e in o.evaluations]
                values[a.name] = np.array(
                    [a.choices.index(v) if a.kind == "choice" else float(v) for v in raw], dtype=float
                )
            margins = np.array([np.nan if e.margin is None else e.margin for e in o.evaluations], dtype=float)
            bound = None if o.boundary is None else (o.boundary_axis, *o.boundary)
            points.append(SearchPoints(o.predictor, values, margins, bound))
        written["figure"] = render_search(
            points, out / "search.png", f"{file.path.name}: {settings.question}"
        )
    return written, failures


def load_report(path: Path) -> dict:
    return json.loads(Path(path).read_text())
