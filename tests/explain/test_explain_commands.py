"""`xhgp explain` (one sample, its figures and JSON; Table 2 over a few samples) and `cf run --explain`."""

from __future__ import annotations

import json

import pytest

from runner.single.report import report_json, validate_report
from runner.single.run import Runner
from tests.test_cli import _run
from xhgp.explain.evaluation import PAPER_TABLE_2

PAPER = "scenarios/paper/stopped_vehicle_ahead.yaml"


def test_explain_one_sample_writes_the_figures_and_json(demo_cache, tmp_path):
    out = tmp_path / "ex"
    proc = _run(
        ["explain", "--method", "attention", "--sequence", "2", "--per-mode", "--out", str(out)], demo_cache
    )
    assert proc.returncode == 0, proc.stderr
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert (
        len(pngs) == 3 and any(p.endswith("-modes.png") for p in pngs) and any("sequence" in p for p in pngs)
    )
    assert all((out / p).read_bytes().startswith(b"\x89PNG") for p in pngs)
    [exported] = list(out.glob("*.json"))
    data = json.loads(exported.read_text())
    assert data[0]["method"] == "attention" and data[0]["target"] == "best"
    targets = {d["target"] for d in data}
    assert {"mode:1", "mode:2"} <= targets  # every mode explained
    assert {d["method"] for d in data} == {"attention", "gnnexplainer"}  # the sequence: both rows
    assert "relation shares" in proc.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["explain", "--target", "mode:99"], "there are 10 modes"),
        (["explain", "--target", "route:no-such-lane", "--method", "attention"], "no sampled traversal"),
        (["explain", "eval"], "needs --split"),
        (["explain", "--token", "abc_def"], "no such instance or sample"),
    ],
)
def test_explain_bad_input_is_one_clear_error(demo_cache, args, message):
    proc = _run(args, demo_cache)
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr


def test_explain_eval_prints_table_2_next_to_the_paper(demo_cache, tmp_path):
    proc = _run(
        [
            "explain",
            "eval",
            "--split",
            "mini_val",
            "--limit",
            "2",
            "--method",
            "attention",
            "--quiet",
            "--out",
            str(tmp_path),
        ],
        demo_cache,
    )
    assert proc.returncode == 0, proc.stderr
    assert (
        "| attention |" in proc.stdout
        and " / ".join(f"{v:.2f}" for v in PAPER_TABLE_2["attention"]) in proc.stdout
    )
    table = json.loads((tmp_path / "table2.json").read_text())
    [result] = table["methods"]
    assert table["samples"] == 2 and result["method"] == "attention"
    f = result["fidelity"]
    assert (
        f["threshold"] == 0.8
        and 0 <= f["fid_plus"] <= 1
        and 0 <= f["fid_minus"] <= 1
        and 0 < f["sparsity"] < 1
    )
    assert len(result["curve"]) == 9 and sum(result["relation_share"].values()) == pytest.approx(
        1.0, abs=1e-3
    )


def test_cf_run_explain_reports_which_interactions_changed(shipped_runner):
    runner = Runner(shipped_runner.predictors, explain="attention")
    result = runner.run(PAPER)
    [v] = [v for v in result.variants if v.status == "ok"]
    x = v.explanation
    assert x is not None and x.factual.method == "attention"
    # the inserted stopped car is a new v2v neighbour of the focal agent: its edge gains importance
    gained = [c for c in x.changes if c[0] == "v2v" and c[1] == "stopped_car"]
    assert gained and gained[0][3] == 0.0 and gained[0][4] > 0.5
    report = report_json(result)
    validate_report(report)
    assert report["variants"][0]["explanation"]["gained"][0]["relation"] in {
        "v2v",
        "p2v",
        "v2l",
        "succ",
        "prox",
    }
    # without --explain the report is as before (the goldens do not change)
    assert "explanation" not in report_json(shipped_runner.run(PAPER))["variants"][0]


def test_one_sample_explained_by_one_library_call_as_the_command_does(demo_cache, demo_nusc, tmp_path):
    from runner.explain_sample import explain_sample
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
    from xhgp.viz.scene_picker import pick_token

    model, _ = load_checkpoint(resolve_checkpoint(None))
    token = pick_token(demo_nusc)
    done = explain_sample(model, demo_nusc, token, "attention", "best", 0, tmp_path / "ex", per_mode=True)
    assert [p.suffix for p in done.written] == [".png", ".png", ".json"] and all(
        p.is_file() for p in done.written
    )
    assert json.loads(done.written[-1].read_text()) == done.exported
    assert done.exported[0]["method"] == "attention" and done.explanation.relation_share()
