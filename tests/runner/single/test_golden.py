"""Every shipped scenario runs and matches its golden report (tests/golden/<scenario>.json).

The comparison is `runner.single.golden.check_golden`, the same as `xhgp cf run FILE --golden DIR`: exact for ids,
counts, strings and expectation results, floats within 2e-3 (absolute) or 1e-3 (relative). A missing golden
fails with the command that writes it; `pytest --update-goldens` rewrites them all. (pytest-regressions and
syrupy compare snapshots exactly or flat numeric tables only; reports are nested JSON with floats, and users
need the same comparison from the command line, so the project keeps its own.)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from runner.shipped import shipped_scenarios
from runner.single.golden import check_golden, write_golden
from runner.single.report import report_json, validate_report

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path

GOLDEN_DIR = Path(__file__).resolve().parents[2] / "golden"
SCENARIOS = shipped_scenarios()


@pytest.fixture(scope="module")
def reports(shipped_runner):
    return {path: report_json(shipped_runner.run(path)) for path in SCENARIOS}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_scenario_matches_its_golden_report(path, reports, request):
    report = reports[path]
    validate_report(report)
    assert all(v["status"] == "ok" for v in report["variants"])
    if request.config.getoption("--update-goldens"):
        write_golden(GOLDEN_DIR, report)
        return
    problems = check_golden(GOLDEN_DIR, report, str(path))
    assert problems == [], "\n".join(problems)


def test_every_golden_belongs_to_a_shipped_scenario(reports):
    names = {r["name"] for r in reports.values()}
    stale = sorted(p.name for p in GOLDEN_DIR.glob("*.json") if p.stem not in names)
    assert stale == [], f"golden reports without a scenario: {stale}"


def test_no_shipped_expectation_fails(reports):
    failing = [
        (r["file"], e["where"], e["name"], e["measured"])
        for r in reports.values()
        for v in r["variants"]
        for e in v["expectations"]
        if e["status"] in ("failed", "error")
    ]
    assert failing == []
