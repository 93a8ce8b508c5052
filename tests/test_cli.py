"""The command line: the demo job works, and bad input gives one clear error (exit 2, no traceback)."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from xhgp.cli import main


@dataclass
class Completed:
    returncode: int
    stdout: str
    stderr: str


def _run(args: list[str], env_cache: Path) -> Completed:
    """`xhgp ARGS` in this process (the demo_cache fixture points $XHGP_CACHE at the test cache)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(args)
        except SystemExit as exc:  # argparse's own errors
            code = exc.code
    return Completed(code, out.getvalue(), err.getvalue())


def test_demo_writes_picture_and_summary(demo_cache, tmp_path):
    proc = _run(["demo", "--out", str(tmp_path / "out")], demo_cache)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["scenes"] == 10 and summary["prediction_tokens"]["mini_train"] > 100
    assert summary["maps"]["singapore-onenorth"]["lane_connector"] > 50
    png = (tmp_path / "out" / "scene.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000
    assert "# Dataset summary" in (tmp_path / "out" / "summary.md").read_text()
    # the main job also runs the shipped paper scenarios: a report and a figure per scenario
    reports = sorted((tmp_path / "out" / "scenarios").glob("*/report.json"))
    assert [r.parent.name for r in reports] == [
        "bicycle-crosses-focal-path",
        "drop-lanes-on-gt-path",
        "stopped-vehicle-ahead",
        "vehicle-in-roundabout",
    ]
    assert all(list(r.parent.glob("*.png")) for r in reports)
    assert "passed" in proc.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["demo", "--dataroot", "/nonexistent/dataroot"], "does not exist"),
        (["demo", "--token", "nounderscore"], "expected INSTANCE_SAMPLE"),
        (["demo", "--token", "abc_def"], "no such instance or sample"),
        (["synth", "--out", "/tmp", "--train-scenes", "1"], "not empty"),
    ],
)
def test_bad_input_is_one_clear_error(demo_cache, tmp_path, args, message):
    proc = _run(args, demo_cache)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_option_values_are_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["synth", "--out", "x", "--val-scenes", "-3"])
    assert exc.value.code == 2
    assert "expected a number >= 0" in capsys.readouterr().err


def test_wrong_version_names_the_candidates(demo_root, capsys):
    assert main(["demo", "--dataroot", str(demo_root), "--version", "v1.0-trainval"]) == 2
    err = capsys.readouterr().err
    assert "v1.0-mini" in err and "Traceback" not in err


def test_synth_without_sumo_says_how_to_install(monkeypatch, tmp_path, capsys):
    from xhgp.synth import sumo_tools

    def missing(name: str) -> str:
        raise sumo_tools.UserError(f"SUMO's `{name}` was not found: {sumo_tools.INSTALL_HINT}")

    monkeypatch.setattr(sumo_tools, "sumo_binary", missing)
    assert main(["synth", "--out", str(tmp_path / "new"), "--quiet"]) == 2
    assert "pip install 'xhgp[synth]'" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()  # nothing written half-way


def test_too_many_scenes_for_a_split(tmp_path, capsys):
    assert main(["synth", "--out", str(tmp_path / "new"), "--mini-val-scenes", "5", "--quiet"]) == 2
    assert "mini_val has only 2 official scene names" in capsys.readouterr().err


def test_show_draws_a_scene_with_edges(demo_cache, tmp_path):
    out = tmp_path / "scene.png"
    proc = _run(["show", "--edges", "--out", str(out)], demo_cache)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes().startswith(b"\x89PNG") and "lane nodes" in proc.stdout


def test_extract_a_few_samples_then_resume(demo_cache, tmp_path):
    args = [
        "extract",
        "--split",
        "mini_val",
        "--limit",
        "8",
        "--out",
        str(tmp_path),
        "--quiet",
        "--workers",
        "1",
    ]
    first = _run(args, demo_cache)
    assert first.returncode == 0, first.stderr
    assert json.loads(first.stdout)["extracted"] == 8
    second = _run(args, demo_cache)
    assert json.loads(second.stdout)["reused"] == 8


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["extract", "--split", "test"], "unknown split 'test'"),
        (["show", "--token", "abc_def"], "unknown prediction token 'abc_def'"),
        (["show", "--dataroot", "/nonexistent"], "does not exist"),
    ],
)
def test_extract_and_show_errors(demo_cache, args, message):
    proc = _run(args, demo_cache)
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr


def test_cf_check_recognises_a_study_file_and_checks_it_as_one(demo_cache, tmp_path):
    study = Path(__file__).resolve().parents[1] / "scenarios" / "studies" / "recall-demo.yaml"
    proc = _run(["cf", "check", str(study)], demo_cache)
    assert proc.returncode == 0, proc.stderr
    assert "ok, a study file: 2 scenario(s), 8 variant(s) applied to split mini_val" in proc.stdout
    bad = tmp_path / "bad-study.yaml"
    bad.write_text(
        "version: 1\nname: b\nsamples: {split: mini_val}\nscenarios:\n  - {name: a, file: gone.yaml}\n"
    )
    proc = _run(["cf", "check", str(bad)], demo_cache)
    assert proc.returncode == 2 and "bad-study.yaml:5:" in proc.stderr and "no such file" in proc.stderr


def test_cf_run_of_a_study_file_names_the_commands_that_run_one(demo_cache, tmp_path):
    study = Path(__file__).resolve().parents[1] / "scenarios" / "studies" / "recall-demo.yaml"
    proc = _run(["cf", "run", str(study), "--out", str(tmp_path / "out")], demo_cache)
    assert proc.returncode == 2, proc.stderr
    assert "recall-demo.yaml:" in proc.stderr and "this is a study file" in proc.stderr
    for command in ("xhgp cf study FILE", "xhgp cf faithfulness FILE", "xhgp cf training-data FILE"):
        assert command in proc.stderr
    assert "unknown key" not in proc.stderr and not (tmp_path / "out").exists()


@pytest.mark.parametrize("town", ["town-train", "town-heldout", "town-grid3x4"])
def test_a_missing_project_town_is_answered_with_the_command_that_makes_it(demo_cache, tmp_path, town):
    from xhgp.data.project_towns import TOWN_COMMANDS

    root = tmp_path / "data" / town
    study = tmp_path / "study.yaml"
    study.write_text(
        f"version: 1\nname: s\nsamples: {{dataroot: {root}, split: val}}\n"
        "scenarios:\n  - {name: a, scenario: {edits: []}}\n"
    )
    proc = _run(["cf", "check", str(study)], demo_cache)
    command = TOWN_COMMANDS[town].replace(f"data/{town}", str(root))
    assert proc.returncode == 2 and "study.yaml:3:" in proc.stderr
    assert f"make it with `{command}`" in proc.stderr
    proc = _run(["cf", "study", str(study), "--out", str(tmp_path / "out")], demo_cache)
    assert proc.returncode == 2 and f"make it with `{command}`" in proc.stderr
    other = tmp_path / "elsewhere"
    study.write_text(study.read_text().replace(str(root), str(other)))
    proc = _run(["cf", "check", str(study)], demo_cache)
    assert proc.returncode == 2 and "does not exist" in proc.stderr and "make it with" not in proc.stderr
