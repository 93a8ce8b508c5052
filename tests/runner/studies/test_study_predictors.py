"""A study with several predictors: rows per predictor under its own key in one store, a predictor's rows
reused when another is added, and the paired differences between predictors (scipy's bootstrap)."""

from __future__ import annotations

import math

import numpy as np

from runner.studies.predictor_comparison import compare_predictors
from runner.studies.report import write_studies
from runner.studies.store import ResultRow, ResultStore
from runner.studies.study import run_study, run_study_all
from tests.runner.studies.test_study import small_study, values
from tests.test_cli import _run
from xhgp.names import DEFAULT_CHECKPOINT_NAME


def test_a_second_predictor_gets_its_own_rows_and_the_first_is_reused(tmp_path, demo_cache):
    study = small_study(tmp_path)
    alone = run_study(study, tmp_path / "out", progress=False)
    xhgp, cv = run_study_all(
        study, tmp_path / "out", progress=False, predictors=[DEFAULT_CHECKPOINT_NAME, "physics:cv"]
    )
    assert xhgp.key == alone.key and xhgp.evaluated == 0 and values(xhgp.rows) == values(alone.rows)
    assert cv.key != xhgp.key and cv.evaluated == 4 and cv.predictor.name == "physics-cv"
    factual = {r.sample: r for r in cv.rows if r.variant == "factual"}
    ok = [r for r in cv.rows if r.variant != "factual" and r.status == "ok"]
    assert ok and all(r.minADE_5 == factual[r.sample].minADE_5 for r in ok)  # lane edits: physics unchanged
    assert all(r.bc_loss is None and r.routes == "{}" for r in cv.rows if r.status == "ok")
    written = write_studies((xhgp, cv), tmp_path / "out", figures=False)
    text = written["predictors"].read_text()
    assert (
        f"### physics-cv - {DEFAULT_CHECKPOINT_NAME}" in text and "| lanes [recall=0.9] | minADE_5 | " in text
    )
    assert (tmp_path / "out" / "physics-cv" / "report.md").is_file()
    assert (tmp_path / "out" / DEFAULT_CHECKPOINT_NAME / "variants.csv").is_file()
    store = ResultStore(tmp_path / "out" / "results.sqlite")
    registered = store.registered()
    store.close()
    assert {k: v["predictor"]["name"] for k, v in registered.items()} == {
        xhgp.key: DEFAULT_CHECKPOINT_NAME,
        cv.key: "physics-cv",
    }  # the store alone says whose rows it holds
    assert registered[cv.key]["predictor"]["identity"] == cv.predictor.identity


def test_cf_study_with_two_predictors_prints_the_paired_differences(tmp_path, demo_cache):
    study = small_study(tmp_path, name="pair")
    proc = _run(
        [
            "cf",
            "study",
            str(study),
            "--predictor",
            "xhgp-town",
            "--predictor",
            "physics:oracle",
            "--out",
            str(tmp_path / "out"),
            "--quiet",
            "--no-figures",
        ],
        demo_cache,
    )
    assert proc.returncode == 0, proc.stderr
    assert "== physics-oracle" in proc.stdout
    assert "minADE_5 change under lanes [recall=0.9]: physics-oracle - xhgp-town = " in proc.stdout
    assert (tmp_path / "out" / "predictors.csv").read_text().startswith("variant,metric,baseline,other")


def _rows(name_shift: float, n: int = 40, seed: int = 0) -> list[ResultRow]:
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        f = 1.0 + rng.random()
        rows.append(ResultRow(sample=f"s{i}", variant="factual", status="ok", error=None, minADE_5=f))
        rows.append(
            ResultRow(
                sample=f"s{i}",
                variant="v",
                status="ok",
                error=None,
                minADE_5=f + name_shift + 0.01 * rng.standard_normal(),
            )
        )
    return rows


def test_paired_differences_recover_a_known_shift_with_an_interval_around_it():
    (d,) = compare_predictors({"a": _rows(0.5), "b": _rows(0.2)}, ["v"], ("minADE_5",), resamples=500)
    assert d.samples == 40 and abs(d.change_baseline - 0.5) < 0.01 and abs(d.change_other - 0.2) < 0.01
    c = d.change_difference
    assert abs(c.value + 0.3) < 0.01 and c.low < c.value < c.high and c.high - c.low < 0.02
    assert d.relative_difference.value < 0 and d.relative_difference.low < d.relative_difference.high


def test_paired_differences_use_only_samples_both_predictors_have():
    a, b = _rows(0.5), _rows(0.2)
    b = [
        r if r.sample != "s3" else ResultRow(sample="s3", variant=r.variant, status="failed", error="boom")
        for r in b
    ]
    (d,) = compare_predictors({"a": a, "b": b}, ["v"], ("minADE_5",), resamples=200)
    assert d.samples == 39


def test_a_metric_whose_factual_mean_is_zero_has_no_relative_change():
    from runner.studies.predictor_comparison import comparison_markdown

    def routes(shift):
        rows = []
        for i in range(20):
            rows.append(ResultRow(sample=f"s{i}", variant="factual", status="ok", route_change=0.0))
            rows.append(ResultRow(sample=f"s{i}", variant="v", status="ok", route_change=shift * (i % 3)))
        return rows

    (d,) = compare_predictors({"a": routes(0.1), "b": routes(0.05)}, ["v"], ("route_change",), resamples=200)
    assert math.isnan(d.relative_baseline) and math.isnan(d.relative_other)
    assert d.change_difference.value < 0  # the change itself is still compared
    row = comparison_markdown([d]).splitlines()[-1]
    assert "inf" not in row and row.endswith("| - | - | - |"), row


def test_the_study_pipeline_is_one_library_call_as_the_command_runs_it(tmp_path, demo_cache):
    from runner.output_folder import LOCK_NAME
    from runner.studies.pipeline import study_and_reports

    study = small_study(tmp_path, name="library")
    done = study_and_reports(
        study, tmp_path / "out", progress=False, predictors=["physics:cv", "physics:oracle"], figures=False
    )
    assert [r.predictor.name for r in done.results] == ["physics-cv", "physics-oracle"]
    assert done.out == tmp_path / "out" and done.written["predictors"].is_file() and done.differences
    assert not (tmp_path / "out" / LOCK_NAME).exists()  # the folder's lock went with the call
    again = study_and_reports(
        study, tmp_path / "out", progress=False, predictors=["physics:cv", "physics:oracle"], figures=False
    )
    assert [r.evaluated for r in again.results] == [0, 0]  # resumed from the store
