"""The test matrix of `xhgp cf run` with several predictors: expectation x predictor.

One row per (file, variant, expectation) - the expectation named by its `file:line` - and one cell per
predictor with its status and measured value. A predictor that failed to predict a variant gets "failed"
cells for that variant's expectations (the variant's error is in its report).
"""

from __future__ import annotations

from dataclasses import dataclass

from runner.results import RunResult
from runner.single.report_text import predictor_label

MARKS = {
    "passed": "pass",
    "failed": "FAIL",
    "known failure": "xfail",
    "unexpectedly passed": "XPASS",
    "error": "ERROR",
    "not available": "n/a",
}


@dataclass(frozen=True)
class MatrixCell:
    status: str
    measured: float | None


@dataclass(frozen=True)
class MatrixRow:
    file: str
    variant: str
    expectation: str
    where: str
    cells: dict[str, MatrixCell]  # predictor name -> cell


def expectation_matrix(per_file: list[tuple[RunResult, ...]]) -> tuple[tuple[str, ...], list[MatrixRow]]:
    """(predictor names, rows) from each file's results, one RunResult per predictor in the same order."""
    names = tuple(predictor_label(r) for r in per_file[0]) if per_file else ()
    rows: dict[tuple[str, str, str], MatrixRow] = {}
    for results in per_file:
        for result in results:
            name = predictor_label(result)
            for v in result.variants:
                for e in v.expectations:
                    key = (result.name, v.id, e.where)
                    if key not in rows:
                        rows[key] = MatrixRow(result.name, v.label or v.id, e.name, e.where, {})
                    rows[key].cells[name] = MatrixCell(e.status, e.measured)
    return names, list(rows.values())


def _cell_text(cell: MatrixCell | None) -> str:
    if cell is None:
        return "-"
    measured = "" if cell.measured is None else f" {cell.measured:.3g}"
    return MARKS[cell.status] + measured


def matrix_markdown(names: tuple[str, ...], rows: list[MatrixRow]) -> str:
    """The matrix as a Markdown table (status and measured value per predictor) with per-predictor totals."""
    out = [
        "| scenario | variant | expectation | " + " | ".join(names) + " |",
        "|---|---|---|" + "---|" * len(names),
    ]
    for r in rows:
        cells = " | ".join(_cell_text(r.cells.get(n)) for n in names)
        out.append(f"| {r.file} | {r.variant} | {r.expectation} ({r.where}) | {cells} |")
    out.append("")
    for n in names:
        counts: dict[str, int] = {}
        for r in rows:
            if n in r.cells:
                counts[r.cells[n].status] = counts.get(r.cells[n].status, 0) + 1
        out.append(f"- {n}: " + (", ".join(f"{c} {s}" for s, c in counts.items()) or "no expectations"))
    return "\n".join(out) + "\n"


def matrix_text(names: tuple[str, ...], rows: list[MatrixRow]) -> str:
    """The matrix for a terminal: fixed-width columns, the expectation shortened."""
    width = max([14, *(len(n) + 2 for n in names)])
    head = f"{'expectation':<60}" + "".join(f"{n:>{width}}" for n in names)
    out = [head, "-" * len(head)]
    for r in rows:
        label = f"{r.file} [{r.variant}] {r.expectation}"
        label = label if len(label) <= 58 else label[:55] + "..."
        out.append(f"{label:<60}" + "".join(f"{_cell_text(r.cells.get(n)):>{width}}" for n in names))
    return "\n".join(out) + "\n"


def matrix_json(names: tuple[str, ...], rows: list[MatrixRow]) -> dict:
    return {
        "predictors": list(names),
        "rows": [
            {
                "scenario": r.file,
                "variant": r.variant,
                "expectation": r.expectation,
                "where": r.where,
                "cells": {n: {"status": c.status, "measured": c.measured} for n, c in r.cells.items()},
            }
            for r in rows
        ],
    }
