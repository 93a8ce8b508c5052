"""Golden reports: a scenario's JSON report pinned in a file and compared on every run.

`check_golden` compares exactly what must be exact - ids, labels, counts, strings, booleans, expectation
results and the structure - and floats within ABS_TOL, or REL_TOL of the larger magnitude. The same function serves
`xhgp cf run FILE --golden DIR [--update]` and the test suite (tests/runner/single/test_golden.py), so users pin
their own scenarios the way the project pins its own.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from runner.single.report import dumps
from xhgp.names import DEFAULT_CHECKPOINT_NAME

ABS_TOL = 2e-3  # metres, m/s, probabilities: above the rounding of modes (1e-3 m), far below any effect
REL_TOL = 1e-3
MAX_SHOWN = 20


def golden_path(directory: Path, report: dict) -> Path:
    """`DIR/<scenario>.json` for the default shipped checkpoint, `DIR/<scenario>.<predictor>.json` for any
    other predictor: goldens are per (scenario, predictor)."""
    predictor = (report.get("predictor") or {}).get("name", DEFAULT_CHECKPOINT_NAME)
    suffix = "" if predictor == DEFAULT_CHECKPOINT_NAME else f".{predictor}"
    return Path(directory) / f"{report['name']}{suffix}.json"


def write_golden(directory: Path, report: dict) -> Path:
    path = golden_path(directory, report)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(dumps(report))
    tmp.replace(path)
    return path


def compare(expected: object, actual: object, path: str = "") -> list[str]:
    """Every difference between two JSON values beyond the tolerances, as 'path: expected X, found Y'."""
    here = path or "(report)"
    if isinstance(expected, bool) or isinstance(actual, bool) or expected is None or actual is None:
        return [] if expected == actual else [f"{here}: expected {expected!r}, found {actual!r}"]
    if isinstance(expected, (int, float)) and isinstance(actual, (int, float)):
        if isinstance(expected, int) and isinstance(actual, int):
            return [] if expected == actual else [f"{here}: expected {expected}, found {actual}"]
        if math.isclose(float(actual), float(expected), rel_tol=REL_TOL, abs_tol=ABS_TOL):
            return []
        return [f"{here}: expected {expected:.6g}, found {actual:.6g} (difference {actual - expected:.3g})"]
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = [f"{here}: key {k!r} missing" for k in expected if k not in actual]
        out += [f"{here}: unexpected key {k!r}" for k in actual if k not in expected]
        for k in expected:
            if k in actual:
                out += compare(expected[k], actual[k], f"{path}.{k}" if path else k)
        return out
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return [f"{here}: expected {len(expected)} items, found {len(actual)}"]
        return [
            d
            for i, (e, a) in enumerate(zip(expected, actual, strict=True))
            for d in compare(e, a, f"{path}[{i}]")
        ]
    return [] if expected == actual else [f"{here}: expected {expected!r}, found {actual!r}"]


def check_golden(directory: Path, report: dict, scenario_file: str = "FILE") -> list[str]:
    """The differences of `report` from its golden file (a missing golden is one difference, with the
    command that writes it)."""
    path = golden_path(directory, report)
    if not path.is_file():
        predictor = (report.get("predictor") or {}).get("name", DEFAULT_CHECKPOINT_NAME)
        option = "" if predictor == DEFAULT_CHECKPOINT_NAME else f" --predictor {predictor}"
        return [
            f"no golden report {path}: write it with `xhgp cf run {scenario_file}{option} --golden {directory} "
            "--update`"
        ]
    try:
        expected = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        return [f"golden report {path} is unreadable ({exc}): rewrite it with --update"]
    diffs = compare(expected, report)
    if len(diffs) > MAX_SHOWN:
        diffs = [*diffs[:MAX_SHOWN], f"... and {len(diffs) - MAX_SHOWN} more differences"]
    return [f"{path}: {d}" for d in diffs]
