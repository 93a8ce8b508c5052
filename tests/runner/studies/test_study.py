"""Studies: the file, the store (resume after a real kill -9, no duplicates, keys), failures as results, the
local and Ray executors agreeing, and the aggregates on hand-made rows."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as scipy_stats

from dsl.study_file import load_study
from runner.studies.aggregate import aggregate
from runner.studies.most_affected import run_most_affected
from runner.studies.report import write_study
from runner.studies.store import ResultRow, ResultStore
from runner.studies.study import run_study
from xhgp.problems import ScenarioError

ROOT = Path(__file__).resolve().parents[3]
DEMO_STUDY = ROOT / "scenarios" / "studies" / "recall-demo.yaml"
TABLE3_STUDY = ROOT / "scenarios" / "studies" / "recall.yaml"


def small_study(
    tmp_path: Path,
    limit: int = 4,
    every: int = 30,
    extra: str = "",
    name: str = "small",
    recalls: str = "0.9, 0.0",
) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        f"version: 1\nname: {name}\nsamples: {{split: mini_train, every: {every}, limit: {limit}}}\n"
        "bootstrap: {resamples: 200}\nmost_affected: 1\nscenarios:\n"
        "  - name: lanes\n    scenario:\n      seed: 3\n      checks: {focal_without_lane: ignore}\n"
        f"      sweep: {{recall: [{recalls}]}}\n      edits:\n        - {{op: lane_recall, recall: '${{recall}}'}}\n"
        "  - name: bikes\n    scenario:\n      edits:\n        - op: remove_agents\n"
        "          agents: {category: vehicle.bicycle, count: 1}\n" + extra
    )
    return path


def values(rows: list[ResultRow]) -> dict:
    return {
        (r.sample, r.variant): (r.status, r.minADE_5, r.MissRate_10, r.route_change, r.routes) for r in rows
    }


def test_the_shipped_study_files_validate():
    table3 = load_study(TABLE3_STUDY)
    assert [s.name for s in table3.scenarios] == ["lanes", "agents"]
    assert [v.params["recall"] for v in table3.scenarios[0].variants] == [1.0, 0.95, 0.9, 0.8, 0.5, 0.2, 0.0]
    assert table3.samples.split == "val" and Path(table3.dataroot).name == "town-train"
    assert load_study(DEMO_STUDY).samples.limit == 12


def test_the_study_key_changes_with_the_checkpoint_the_code_and_the_settings():
    spec = load_study(DEMO_STUDY)
    key = spec.settings_key("digest-a", 1)
    assert key == load_study(DEMO_STUDY).settings_key("digest-a", 1)  # stable
    assert key != spec.settings_key("digest-b", 1) and key != spec.settings_key("digest-a", 2)


def test_a_bad_study_file_is_located(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        "version: 1\nname: bad\nsamples: {split: vall}\nscenarios:\n  - name: a\n"
        "    scenario: {scene: {token: a_b}, edits: [{op: lane_recal}]}\n"
    )
    with pytest.raises(ScenarioError) as exc:
        load_study(path)
    text = str(exc.value)
    assert "bad.yaml:3:" in text and "(did you mean val?)" in text
    assert "take their scene from its samples" in text


def test_a_small_study_runs_records_failures_and_reuses_its_results(tmp_path, demo_cache):
    study = small_study(tmp_path)
    first = run_study(study, tmp_path / "out", progress=False)
    assert len(first.tokens) == 4 and first.evaluated == 4 and first.reused == 0
    assert len(first.rows) == 4 * (1 + 3)  # the factual row and three variants per sample
    failed = [r for r in first.rows if r.status == "failed"]
    assert failed and all(
        "count" in r.error or "matches" in r.error for r in failed
    )  # no single bicycle there
    assert all(r.minADE_5 is None for r in failed)
    again = run_study(study, tmp_path / "out", progress=False)
    assert again.evaluated == 0 and again.reused == 4 and values(again.rows) == values(first.rows)
    written = write_study(first, tmp_path / "out", export=True)
    assert (tmp_path / "out" / "variants.csv").is_file() and written["report"].read_text().startswith(
        "# Study small"
    )
    assert written["figure"].read_bytes().startswith(b"\x89PNG")
    assert {"results.csv", "results.parquet"} <= set(written)
    db = sqlite3.connect(first.store)
    assert db.execute("SELECT COUNT(*) FROM results").fetchone()[0] == 16  # no duplicates after the rerun
    # another setting never reuses old results
    reseeded = tmp_path / "reseeded.yaml"
    reseeded.write_text(study.read_text().replace("version: 1\n", "version: 1\nmodel_seed: 4\n", 1))
    other = run_study(reseeded, tmp_path / "out", progress=False)
    assert other.key != first.key and other.evaluated == 4


def test_a_study_killed_with_sigkill_resumes_without_losing_or_duplicating_results(tmp_path, demo_cache):
    study = small_study(tmp_path, limit=40, every=4, name="killed", recalls="0.95, 0.9, 0.8, 0.5, 0.2, 0.0")
    per_sample = 1 + 6 + 1
    reference = run_study(study, tmp_path / "reference", progress=False)
    out = tmp_path / "run"
    env = {**os.environ, "XHGP_CACHE": str(demo_cache)}
    cmd = [
        sys.executable,
        "-m",
        "xhgp.cli",
        "cf",
        "study",
        str(study),
        "--out",
        str(out),
        "--quiet",
        "--commit-every",
        "1",
        "--no-figures",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    store = out / "results.sqlite"
    deadline = time.time() + 120
    stored = 0
    while time.time() < deadline and proc.poll() is None:
        if store.is_file():
            try:
                stored = (
                    sqlite3.connect(store, timeout=1).execute("SELECT COUNT(*) FROM results").fetchone()[0]
                )
            except sqlite3.Error:
                stored = 0
            if stored >= 3 * per_sample:  # three samples in: killed mid-study
                break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 0 < stored < 40 * per_sample, "the study finished before it could be killed"
    resumed = run_study(study, out, progress=False)
    assert resumed.reused >= 3 and resumed.evaluated == 40 - resumed.reused > 0
    assert values(resumed.rows) == values(reference.rows)
    assert sqlite3.connect(store).execute("SELECT COUNT(*) FROM results").fetchone()[0] == 40 * per_sample


def test_the_shipped_demo_study_runs(tmp_path, demo_cache):
    result = run_study(DEMO_STUDY, tmp_path / "demo", progress=False)
    lanes = [v for v in result.variants if v.variant.startswith("lanes/")]
    agents = [v for v in result.variants if v.variant.startswith("agents/")]
    assert lanes[-1].relative["minADE_5"].value > agents[-1].relative["minADE_5"].value  # lanes matter more


def test_ray_and_local_executors_give_exactly_the_same_results(tmp_path, demo_cache):
    pytest.importorskip("ray")
    study = small_study(tmp_path, limit=3, every=40, name="executors")
    local = run_study(study, tmp_path / "local", workers=1, progress=False)
    ray_run = run_study(study, tmp_path / "ray", workers=2, executor="ray", progress=False)
    assert ray_run.evaluated == 3 and values(ray_run.rows) == values(local.rows)


def test_two_local_worker_processes_give_the_same_results(tmp_path, demo_cache):
    study = small_study(tmp_path, limit=3, every=40, name="processes")
    one = run_study(study, tmp_path / "one", workers=1, progress=False)
    two = run_study(study, tmp_path / "two", workers=2, progress=False)
    assert values(two.rows) == values(one.rows)


def test_aggregates_on_hand_made_rows():
    rows = []
    for i, (f, v) in enumerate([(1.0, 2.0), (2.0, 2.0), (3.0, 5.0), (2.0, 3.0)]):
        rows.append(ResultRow(sample=f"s{i}", variant="factual", status="ok", minADE_5=f))
        rows.append(ResultRow(sample=f"s{i}", variant="a/x", status="ok", minADE_5=v))
    rows.append(ResultRow(sample="s4", variant="factual", status="ok", minADE_5=10.0))
    rows.append(ResultRow(sample="s4", variant="a/x", status="failed", error="no bicycle"))
    factual, (stats,) = aggregate(rows, ["a/x"], ("minADE_5",), resamples=4000, confidence=0.9, seed=1)
    assert factual.means["minADE_5"].value == pytest.approx(18.0 / 5)
    assert stats.samples == 4 and stats.failed == 1
    assert stats.means["minADE_5"].value == pytest.approx(3.0)
    assert stats.factual["minADE_5"].value == pytest.approx(2.0)  # the factual mean of the same 4 samples
    assert stats.change["minADE_5"].value == pytest.approx(
        1.0
    )  # (1 + 0 + 2 + 1) / 4, the failed sample left out
    assert stats.relative["minADE_5"].value == pytest.approx(
        12.0 / 8.0 - 1.0
    )  # means over the same 4 samples
    low, high = stats.change["minADE_5"].low, stats.change["minADE_5"].high
    assert 0.0 <= low < 1.0 < high <= 2.0  # the resampled means of {1, 0, 2, 1} lie within [0, 2]


def test_aggregate_intervals_are_scipys_paired_bca_bootstrap():
    rng = np.random.default_rng(4)
    f = rng.gamma(2.0, 1.0, size=40)
    v = f * 1.3 + rng.normal(0.0, 0.2, size=40)
    rows = [
        ResultRow(sample=f"s{i:02d}", variant="factual", status="ok", minADE_5=float(x))
        for i, x in enumerate(f)
    ]
    rows += [
        ResultRow(sample=f"s{i:02d}", variant="a/x", status="ok", minADE_5=float(x)) for i, x in enumerate(v)
    ]
    _, (stats,) = aggregate(rows, ["a/x"], ("minADE_5",), resamples=999, confidence=0.9, seed=7)
    expected = scipy_stats.bootstrap(
        (f, v),
        lambda a, b, axis: np.mean(b, axis=axis) / np.mean(a, axis=axis) - 1.0,
        paired=True,
        vectorized=True,
        confidence_level=0.9,
        n_resamples=999,
        method="BCa",
        random_state=np.random.default_rng(7),
    ).confidence_interval
    relative = stats.relative["minADE_5"]
    assert (relative.low, relative.high) == pytest.approx((expected.low, expected.high))
    assert relative.low < relative.value < relative.high
    change = stats.change["minADE_5"]
    assert change.value == pytest.approx(float(np.mean(v - f)))
    assert change.low < change.value < change.high
    again = aggregate(rows, ["a/x"], ("minADE_5",), resamples=999, confidence=0.9, seed=7)[1][0]
    assert again == stats  # seeded: the same intervals every run


def test_a_store_that_is_not_sqlite_is_a_clear_error(tmp_path):
    from xhgp.errors import UserError

    bad = tmp_path / "results.sqlite"
    bad.write_text("not a database")
    with pytest.raises(UserError, match="not a readable SQLite database"):
        ResultStore(bad)


def test_the_most_affected_pairs_are_run_before_the_report_and_writing_it_runs_no_model(
    tmp_path, demo_cache, monkeypatch
):
    study = small_study(tmp_path, name="affected")
    out = tmp_path / "out"
    result = run_study(study, out, progress=False)
    runs = run_most_affected(result, out)
    assert len(runs) == 1 and runs[0].path.parent == out / "most-affected"
    assert runs[0].run.samples[0].token in runs[0].path.read_text()  # the scenario names its sample

    def no_model(*args, **kwargs):
        raise AssertionError("write_study ran a model")

    monkeypatch.setattr("runner.single.run.Runner.from_specs", no_model)
    report = write_study(result, out, figures=False, affected=runs)["report"].read_text()
    link = f"most-affected/{runs[0].path.stem}/report.md"
    assert f"[report]({link})" in report and (out / link).is_file()  # the link leads to the written report
