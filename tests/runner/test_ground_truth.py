"""The true counterfactual future in `xhgp cf run`: simulated for world edits, recorded for perception edits,
none (with the reason) where SUMO cannot express the edit or the dataroot cannot be re-simulated."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from dsl.compiler import compile_file
from runner.single.report import report_json, validate_report
from runner.single.report_text import text_summary
from runner.studies.faithfulness import faithfulness_markdown, run_faithfulness
from tests.test_cli import _run
from xhgp.errors import UserError
from xhgp.names import DEFAULT_CHECKPOINT_NAME
from xhgp.problems import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
STOPPED = ROOT / "scenarios" / "paper" / "stopped_vehicle_ahead.yaml"
BICYCLE = ROOT / "scenarios" / "paper" / "bicycle_crosses_focal_path.yaml"
TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"
AGREES = "  - name: slows as traffic does\n    quantity: speed_change_agrees_with_simulation\n    at: 6 s\n"
CLOSER = "  - name: closer to the true future\n    quantity: simulated_min_ade\n    k: 5\n    of: change\n    below: 0 m\n"


def _scenario(tmp_path: Path, edits: str, expect: str = "", scene: str = f"{{token: {TOKEN}}}") -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(
        f"version: 1\nname: gt\nscene: {scene}\nseed: 7\nedits:\n{edits}"
        + (f"expect:\n{expect}" if expect else "")
    )
    return path


STOP_CAR = (
    "  - op: insert_agent\n    id: stopped_car\n    category: vehicle.car\n"
    "    placement: {ahead_of: {agent: focal, distance: 12 m, along: lane}}\n    motion: {stopped: true}\n"
)


def test_a_world_edit_gets_its_simulated_future_scored_and_drawn(tmp_path, shipped_runner):
    result = shipped_runner.run(_scenario(tmp_path, STOP_CAR, AGREES + CLOSER))
    (v,) = result.variants
    truth = v.ground_truth.truth
    assert truth.source == "simulated" and "insert_agent" in truth.reason
    assert truth.speed[-1] < 0.3 < truth.recorded_speed[-1], (
        "traffic stops behind the car; the recording drove on"
    )
    assert truth.manoeuvre == "stop" and truth.recorded_manoeuvre != "stop"
    assert set(v.ground_truth.counterfactual_accuracy) == {
        "minADE_5",
        "minADE_10",
        "MissRate_5",
        "MissRate_10",
        "minFDE_1",
    }
    assert [e.status for e in v.expectations] == ["passed", "passed"], [e.message for e in v.expectations]
    report = report_json(result)
    validate_report(report)
    gt = report["variants"][0]["ground_truth"]
    assert gt["source"] == "simulated" and len(gt["future"]) == 12 and gt["true_speed_change"][-1] < -5
    assert "simulated future (re-simulated with insert_agent)" in text_summary(result)


def test_perception_edits_keep_the_recorded_future(tmp_path, shipped_runner):
    result = shipped_runner.run(
        _scenario(tmp_path, "  - {op: lane_recall, recall: 80 %}\n  - {op: agent_recall, recall: 50 %}\n")
    )
    truth = result.variants[0].ground_truth.truth
    assert truth.source == "recorded" and "perception" in truth.reason
    assert (truth.future == result.variants[0].factual_scene.focal.future).all()


def test_an_edit_sumo_cannot_express_has_no_ground_truth_and_expectations_on_it_are_errors(
    tmp_path, shipped_runner
):
    text = BICYCLE.read_text().split("expect:")[0] + "expect:\n" + AGREES
    path = tmp_path / "bicycle.yaml"
    path.write_text(text)
    (v,) = shipped_runner.run(path).variants
    assert v.ground_truth.truth.source == "none" and v.ground_truth.truth.future is None
    assert "changes an agent's past" in v.ground_truth.truth.reason
    assert not v.ground_truth.counterfactual_accuracy, "no silent fallback to the recorded future"
    (e,) = v.expectations
    assert e.status == "error" and "no simulated future" in e.message


def test_a_pedestrian_walking_onto_the_crosswalk_ahead_is_simulated(tmp_path, shipped_runner):
    edits = (
        "  - op: insert_agent\n    id: walker\n    category: human.pedestrian.adult\n"
        "    placement: {on_crosswalk: {agent: focal, within: 40 m}}\n    motion: {constant_speed: 1.3 m/s}\n"
    )
    (v,) = shipped_runner.run(_scenario(tmp_path, edits)).variants
    assert v.ground_truth.truth.source == "simulated", v.ground_truth.truth.reason
    assert "walker" in v.edited_agents


def test_a_pedestrian_off_the_footways_has_no_ground_truth(tmp_path, shipped_runner):
    edits = "  - op: insert_agent\n    category: human.pedestrian.adult\n    placement: {at: {x: 40 m, y: 70 m}}\n"
    path = _scenario(tmp_path, edits)
    path.write_text(path.read_text() + "checks: {off_map: ignore, off_road: ignore}\n")
    truth = shipped_runner.run(path).variants[0].ground_truth.truth
    assert truth.source == "none" and "footway or crossing" in truth.reason


def test_a_dataroot_without_the_resimulation_folder_skips_it_with_one_line(tmp_path, demo_root, demo_cache):
    copy = tmp_path / "nuscenes"
    shutil.copytree(demo_root, copy, ignore=shutil.ignore_patterns("xhgp-resim"))
    path = _scenario(tmp_path, STOP_CAR, scene=f"{{dataroot: {copy}, version: v1.0-mini, token: {TOKEN}}}")
    proc = _run(
        ["cf", "run", str(path), "--out", str(tmp_path / "out"), "--noise-seeds", "1", "--no-figures"],
        demo_cache,
    )
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if "re-simulation" in line]
    assert (
        len(lines) == 1
        and "no true counterfactual future: the dataroot has no re-simulation folder" in lines[0]
    )
    report = json.loads((tmp_path / "out" / "gt" / "report.json").read_text())
    assert report["variants"][0]["ground_truth"]["source"] == "none"


def test_no_resim_leaves_the_report_without_ground_truth(tmp_path, demo_cache):
    path = _scenario(tmp_path, STOP_CAR)
    proc = _run(
        [
            "cf",
            "run",
            str(path),
            "--out",
            str(tmp_path / "out"),
            "--noise-seeds",
            "1",
            "--no-figures",
            "--no-resim",
        ],
        demo_cache,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "out" / "gt" / "report.json").read_text())
    assert "ground_truth" not in report["variants"][0]


def test_world_changes_are_classified_per_edit(tmp_path, demo_cache):
    edits = STOP_CAR + (
        "  - op: remove_agents\n    agents: {category: 'vehicle.*', ahead_of: focal, nearest: 1, allow_empty: true}\n"
        "  - {op: lane_recall, recall: 90 %}\n  - op: modify_trajectory\n    agents: {role: other}\n"
        "    shift: {x: 0 m, y: 0 m}\n"
    )
    (c,) = compile_file(_scenario(tmp_path, edits))
    kinds = [(w.edit, w.op, w.kind) for w in c.world]
    assert (
        kinds[0] == (0, "insert_agent", "insert")
        and c.world[0].stopped
        and c.world[0].inserted.instance_token == "stopped_car"
    )
    assert kinds[1][2] in ("remove", "none") and kinds[2] == (2, "lane_recall", "perception")
    assert kinds[3] == (3, "modify_trajectory", "none"), "an identity shift changes nothing in the world"


def test_a_threshold_on_the_sign_agreement_is_a_located_error(tmp_path, demo_cache):
    path = _scenario(tmp_path, STOP_CAR, AGREES + "    above: 0.5\n")
    with pytest.raises(ScenarioError, match="takes no threshold"):
        compile_file(path)


def _faithfulness_demo(tmp_path: Path, every: int, limit: int) -> Path:
    """The shipped demo faithfulness study on every `every`-th sample, at most `limit` of them."""
    study = tmp_path / "faith.yaml"
    study.write_text(
        (ROOT / "scenarios" / "studies" / "faithfulness-demo.yaml")
        .read_text()
        .replace("  every: 6\n", f"  every: {every}\n  limit: {limit}\n")
    )
    return study


def test_faithfulness_scores_the_model_against_the_physics_floor(tmp_path, demo_cache):
    rows = run_faithfulness(_faithfulness_demo(tmp_path, 40, 12), progress=False)
    by = {(r.variant.split("/")[0], r.predictor): r for r in rows}
    stopped = by[("stopped_ahead", DEFAULT_CHECKPOINT_NAME)]  # run_faithfulness scores the default
    assert stopped.simulated >= 8 and stopped.true_change_6s < -1.0, "stopped cars ahead slow traffic down"
    assert math.isfinite(stopped.corr_3s) and 0.0 <= stopped.sign_6s <= 1.0
    for name in ("physics-cv", "physics-oracle"):
        floor = by[("stopped_ahead", name)]
        assert floor.predicted_change_6s == 0.0 and math.isnan(floor.corr_6s), "physics ignores other agents"
        assert floor.min_ade_5_factual == floor.min_ade_5_counterfactual
    assert 0.0 <= stopped.near_inserted <= 1.0, "the probability of modes driving into the stopped car"
    assert all(
        math.isnan(r.near_inserted) for r in rows if not r.variant.startswith(("stopped", "pedestrian"))
    )
    cv = by[("stopped_ahead", "physics-cv")].near_inserted
    assert 0.0 < cv <= 1.0, "constant velocity drives into some of the stopped cars (one mode per sample)"
    assert "| stopped_ahead/" in faithfulness_markdown(rows)
    assert "Guards against a model that slows everywhere" in faithfulness_markdown(rows)
    (binned,) = stopped.corr_6s_by_distance.items()  # every stopped car is inserted 30 m ahead
    assert binned[0] == "20-35 m" and binned[1][0] == stopped.simulated
    for r in rows:
        assert r.no_effect_samples <= r.simulated and r.moving_samples <= r.simulated
        if r.predictor.startswith("physics") and r.no_effect_samples:
            assert r.no_effect_within_noise == 1.0, "no change at all is within any noise floor"
        if r.moving_samples:
            assert 0.0 <= r.stop_probability <= 1.0 and 0.0 <= r.top_mode_stops <= 1.0
    behind = by[("stopped_behind", DEFAULT_CHECKPOINT_NAME)]
    assert behind.no_effect_samples > 0, "a car stopped behind changes nothing for the simulated traffic"


def test_faithfulness_scores_any_predictor(tmp_path, demo_cache):
    rows = run_faithfulness(
        _faithfulness_demo(tmp_path, 80, 6),
        progress=False,
        predictors=["examples.constant_acceleration:ConstantAcceleration", "physics:cv"],
    )
    assert {r.predictor for r in rows} == {"const-accel-lane", "physics-cv"}
    mine = [r for r in rows if r.predictor == "const-accel-lane" and r.simulated]
    assert mine and all(r.predicted_change_6s == 0.0 for r in mine), "it reads the focal agent's history only"


BROKEN_PREDICTOR = """
from xhgp.inference import Capability


class Broken:
    name = "broken"
    capabilities = frozenset[Capability]()
    identity = "broken v1"

    def predict(self, inputs, seed):
        raise RuntimeError("the user's predictor fails")
"""


def test_a_predictor_that_fails_beside_the_resimulation_stops_it_and_says_why(
    tmp_path, demo_cache, monkeypatch
):
    (tmp_path / "broken_predictor.py").write_text(BROKEN_PREDICTOR)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(UserError, match="the user's predictor fails"):
        run_faithfulness(
            _faithfulness_demo(tmp_path, 10, 60), progress=False, predictors=["broken_predictor:Broken"]
        )
