"""Several predictors in one `xhgp cf run`: a report per predictor, the expectation x predictor matrix,
known failures declared for one predictor, goldens per (scenario, predictor), and bad SPECs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from runner.single.golden import check_golden, golden_path
from runner.single.report import validate_report
from runner.single.run import run_file
from tests.test_cli import _run
from xhgp.names import DEFAULT_CHECKPOINT_NAME

ROOT = Path(__file__).resolve().parents[3]
STOPPED = ROOT / "scenarios" / "paper" / "stopped_vehicle_ahead.yaml"
DROP_LANES = ROOT / "scenarios" / "paper" / "drop_lanes_on_gt_path.yaml"
SEARCHED = ROOT / "scenarios" / "search" / "stopped-car-distance.yaml"
GOLDEN_DIR = ROOT / "tests" / "golden"
USER = "examples.constant_acceleration:ConstantAcceleration"


def test_several_predictors_give_a_report_each_the_matrix_and_side_by_side_figures(tmp_path, demo_cache):
    out = tmp_path / "out"
    proc = _run(
        [
            "cf",
            "run",
            str(STOPPED),
            str(DROP_LANES),
            "--predictor",
            DEFAULT_CHECKPOINT_NAME,
            "--predictor",
            "physics:oracle",
            "--predictor",
            USER,
            "--out",
            str(out),
        ],
        demo_cache,
    )
    assert proc.returncode == 1, proc.stderr  # the physics oracle does not slow down for the stopped car
    header = next(line for line in proc.stdout.splitlines() if line.startswith("expectation"))
    assert header.split()[1:] == [DEFAULT_CHECKPOINT_NAME, "physics-oracle", "const-accel-lane"]
    for name in ("stopped-vehicle-ahead", "drop-lanes-on-gt-path"):
        for predictor in (DEFAULT_CHECKPOINT_NAME, "physics-oracle", "const-accel-lane"):
            report = json.loads((out / name / predictor / "report.json").read_text())
            validate_report(report)
            assert report["predictor"]["name"] == predictor
        assert list((out / name).glob(f"{name}-*-predictors.png"))
    xhgp = json.loads((out / "stopped-vehicle-ahead" / DEFAULT_CHECKPOINT_NAME / "report.json").read_text())
    assert check_golden(GOLDEN_DIR, xhgp) == []  # one predictor among several: the same report as alone
    matrix = json.loads((out / "matrix.json").read_text())
    cells = {(r["scenario"], r["expectation"]): r["cells"] for r in matrix["rows"]}
    slows = cells[("stopped-vehicle-ahead", "the predictions slow down")]
    assert (
        slows[DEFAULT_CHECKPOINT_NAME]["status"] == "passed" and slows["physics-oracle"]["status"] == "failed"
    )
    routes = cells[("drop-lanes-on-gt-path", "the route distribution moves")]
    assert routes[DEFAULT_CHECKPOINT_NAME]["status"] == "passed"
    assert routes["physics-oracle"] == {"status": "not available", "measured": None}
    assert routes["const-accel-lane"]["status"] == "not available"
    assert "| stopped-vehicle-ahead | base | the predictions slow down" in (out / "matrix.md").read_text()


def _one_expectation(tmp_path: Path, declared_for: str) -> Path:
    text = STOPPED.read_text()
    head = text[: text.index("expect:")]
    path = tmp_path / "slows.yaml"
    path.write_text(
        head + "expect:\n  - name: slows down\n    quantity: mean_speed\n    at: 6 s\n"
        "    of: relative_change\n    below: -30 %\n    known_failure: physics reads the history only\n"
        f"    known_failure_for: [{declared_for}]\n"
    )
    return path


def _pair(path: Path, out: Path) -> list[str]:
    """`cf run PATH` with xhgp-town and physics:cv, fast (no re-simulation, no figures, one noise seed)."""
    predictors = ["--predictor", "xhgp-town", "--predictor", "physics:cv"]
    return [
        "cf",
        "run",
        str(path),
        *predictors,
        "--no-resim",
        "--no-figures",
        "--noise-seeds",
        "1",
        "--out",
        str(out),
    ]


def test_a_known_failure_can_be_declared_for_one_predictor(tmp_path, demo_cache):
    proc = _run(_pair(_one_expectation(tmp_path, "physics-cv"), tmp_path / "out"), demo_cache)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    reports = {
        p: json.loads((tmp_path / "out" / "stopped-vehicle-ahead" / p / "report.json").read_text())
        for p in ("xhgp-town", "physics-cv")
    }
    status = {p: r["variants"][0]["expectations"][0]["status"] for p, r in reports.items()}
    assert status == {"xhgp-town": "passed", "physics-cv": "known failure"}
    wrong = _one_expectation(tmp_path, "physics-oracle")  # declared for another predictor: physics-cv fails
    proc = _run(_pair(wrong, tmp_path / "out2"), demo_cache)
    assert proc.returncode == 1 and "FAIL" in proc.stdout


def test_goldens_are_per_scenario_and_predictor(tmp_path, demo_cache):
    args = [
        *_pair(_one_expectation(tmp_path, "physics-cv"), tmp_path / "out"),
        "--golden",
        str(tmp_path / "golden"),
    ]
    assert _run([*args, "--update"], demo_cache).returncode == 0
    assert sorted(p.name for p in (tmp_path / "golden").iterdir()) == [
        "stopped-vehicle-ahead.physics-cv.json",
        "stopped-vehicle-ahead.xhgp-town.json",  # no longer the default: its goldens carry its name
    ]
    assert _run(args, demo_cache).returncode == 0
    default = {"name": "s", "predictor": {"name": DEFAULT_CHECKPOINT_NAME}}
    assert golden_path(Path("g"), default) == Path("g/s.json")
    assert golden_path(Path("g"), {"name": "s", "predictor": {"name": "xhgp-town"}}) == Path(
        "g/s.xhgp-town.json"
    )


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("no_such_module_here:Model", "cannot import 'no_such_module_here'"),
        ("physics:kalman", "no such physics baseline"),
    ],
)
def test_a_bad_spec_exits_2_and_writes_nothing(tmp_path, demo_cache, spec, message):
    proc = _run(["cf", "run", str(STOPPED), "--predictor", spec, "--out", str(tmp_path / "out")], demo_cache)
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_a_predictor_returning_nan_modes_exits_2_naming_it_and_writes_nothing(
    tmp_path, demo_cache, monkeypatch
):
    (tmp_path / "nan_predictor.py").write_text(
        "import numpy as np\nfrom xhgp.inference import Prediction\n"
        "class NaN:\n    name = 'nan-modes'\n    capabilities = frozenset()\n    identity = 'x'\n"
        "    def predict(self, inputs, seed):\n        m = np.full((1, 12, 2), np.nan)\n"
        "        return [Prediction.of_modes(i.scene.token, seed, m, m, np.ones(1)) for i in inputs]\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    proc = _run(
        [
            "cf",
            "run",
            str(STOPPED),
            "--predictor",
            "nan_predictor:NaN",
            "--no-resim",
            "--out",
            str(tmp_path / "out"),
        ],
        demo_cache,
    )
    assert proc.returncode == 2, proc.stderr
    assert "predictor nan-modes (nan_predictor:NaN)" in proc.stderr and "NaN" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_example_user_predictor_runs_on_every_paper_scenario(demo_cache):
    from runner.shipped import shipped_scenarios
    from runner.single.report import report_json

    results = {}
    for path in shipped_scenarios("paper"):
        (result,) = run_file(path, predictors=[USER], noise_seeds=1, resimulate=False)
        validate_report(report_json(result))
        assert result.predictor.kind == "user" and all(v.status == "ok" for v in result.variants), path
        results[result.name] = {e.name: e.status for e in result.expectations}
    assert len(results) == 4
    assert set(results["drop-lanes-on-gt-path"].values()) == {"not available"}  # route expectations
    assert (
        results["stopped-vehicle-ahead"]["stopping gains probability"] == "failed"
    )  # it ignores other agents


def test_an_identity_edit_leaves_a_physics_prediction_identical(demo_cache):
    (result,) = run_file(
        ROOT / "scenarios" / "examples" / "identity_edits.yaml",
        predictors=["physics:cv"],
        noise_seeds=1,
        resimulate=False,
    )
    assert result.variants[0].diff.identical and result.passed  # NaN BC losses compare equal


def test_run_file_takes_predictors_for_notebooks(demo_cache):
    results = run_file(DROP_LANES, predictors=["physics:cv", USER], noise_seeds=1, resimulate=False)
    assert [r.predictor.name for r in results] == ["physics-cv", "const-accel-lane"]
    assert all(e.status == "not available" for r in results for e in r.expectations)
    assert all(r.passed for r in results)  # not available is neither passed nor failed


def test_two_predictors_of_one_name_are_refused():
    from runner.single.run import Runner
    from xhgp.inference.predictor_spec import PredictorError, check_distinct_names, load_predictor

    with pytest.raises(PredictorError, match="physics-cv given twice"):
        Runner((load_predictor("physics:cv"), load_predictor("physics:cv")))
    check_distinct_names([load_predictor("physics:cv"), load_predictor("physics:oracle")])  # distinct: fine


def test_the_true_future_is_the_re_simulated_future_of_each_variant_and_the_recorded_one_of_the_factual(
    demo_cache,
):
    import numpy as np

    from runner.single.run import Runner

    runner = Runner.from_specs(["true-future"])
    try:
        result = runner.run(STOPPED)
    finally:
        runner.close()
    variant = result.variants[0]
    truth = variant.ground_truth.truth
    assert truth.source == "simulated"
    np.testing.assert_allclose(variant.summary.modes[0], truth.future, atol=1e-5)
    np.testing.assert_allclose(
        result.samples[0].factual.modes[0], variant.factual_scene.focal.future, atol=1e-5
    )
    assert variant.summary.probabilities.tolist() == [1.0]
    assert not np.allclose(truth.future, variant.factual_scene.focal.future)  # the stopped car changes it


def test_the_true_future_needs_re_simulation_and_is_refused_where_nothing_gives_it(tmp_path, demo_cache):
    proc = _run(
        ["cf", "run", str(STOPPED), "--predictor", "true-future", "--no-resim", "--out", str(tmp_path)],
        demo_cache,
    )
    assert proc.returncode == 2 and "needs re-simulation: drop --no-resim" in proc.stderr, proc.stderr
    search_out = tmp_path / "search"
    proc = _run(
        ["cf", "search", str(SEARCHED), "--predictor", "true-future", "--no-resim", "--out", str(search_out)],
        demo_cache,
    )
    assert proc.returncode == 2 and "needs re-simulation" in proc.stderr and not search_out.exists()
    from xhgp.errors import UserError
    from xhgp.inference.predictor_spec import load_predictor

    with pytest.raises(UserError, match="given by `xhgp cf run` and `xhgp cf search`"):
        load_predictor("true-future").predict([], 0)
