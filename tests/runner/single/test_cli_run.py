"""`xhgp cf run`: exit codes, outputs, golden files, and the same report in another process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from runner.single.report import report_json, validate_report
from tests.test_cli import _run

ROOT = Path(__file__).resolve().parents[3]
IDENTITY = ROOT / "scenarios" / "examples" / "identity_edits.yaml"
STOPPED = ROOT / "scenarios" / "paper" / "stopped_vehicle_ahead.yaml"


def _failing_copy(tmp_path: Path) -> Path:
    path = tmp_path / "too_slow.yaml"
    path.write_text(
        STOPPED.read_text().replace("name: stopped-vehicle-ahead", "name: too-slow")
        + "  - name: impossible\n    quantity: mean_speed\n    at: 6 s\n    above: 100 m/s\n"
    )
    return path


def test_a_passing_file_exits_0_and_writes_report_markdown_and_figure(tmp_path, demo_cache):
    proc = _run(
        ["cf", "run", str(IDENTITY), "--out", str(tmp_path / "out"), "--noise-seeds", "1"], demo_cache
    )
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out" / "identity-edits"
    report = json.loads((out / "report.json").read_text())
    validate_report(report)
    assert report["outcome"] == "passed" and report["variants"][0]["diff"]["identical"]
    assert "PASS" in proc.stdout and "identical to the factual prediction" in proc.stdout
    assert "| identical to the factual prediction | passed |" in (out / "report.md").read_text()
    assert (out / f"identity-edits-{report['variants'][0]['id']}.png").read_bytes().startswith(b"\x89PNG")


def test_a_failed_expectation_exits_1_with_its_value_and_line(tmp_path, demo_cache):
    proc = _run(
        ["cf", "run", str(_failing_copy(tmp_path)), "--out", str(tmp_path / "out"), "--no-figures"],
        demo_cache,
    )
    assert proc.returncode == 1
    line = len(STOPPED.read_text().splitlines()) + 1  # the appended expectation
    assert "FAIL" in proc.stdout and f"too_slow.yaml:{line} impossible: measured" in proc.stdout


def test_a_bad_file_exits_2_and_nothing_is_written(tmp_path, demo_cache):
    bad = tmp_path / "bad.yaml"
    bad.write_text(IDENTITY.read_text().replace("recall: 100 %", "recall: 100 kg", 1))
    proc = _run(["cf", "run", str(IDENTITY), str(bad), "--out", str(tmp_path / "out")], demo_cache)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "bad.yaml:" in proc.stderr and "unknown unit 'kg'" in proc.stderr
    assert not (tmp_path / "out").exists()
    proc = _run(["cf", "run", str(IDENTITY), "--update"], demo_cache)
    assert proc.returncode == 2 and "--update needs --golden" in proc.stderr


def test_golden_missing_then_written_then_compared(tmp_path, demo_cache):
    args = [
        "cf",
        "run",
        str(IDENTITY),
        "--out",
        str(tmp_path / "out"),
        "--no-figures",
        "--noise-seeds",
        "1",
        "--golden",
        str(tmp_path / "golden"),
    ]
    missing = _run(args, demo_cache)
    assert missing.returncode == 1 and "--golden" in missing.stderr and "--update" in missing.stderr
    assert _run([*args, "--update"], demo_cache).returncode == 0
    assert _run(args, demo_cache).returncode == 0
    golden = tmp_path / "golden" / "identity-edits.json"
    data = json.loads(golden.read_text())
    data["variants"][0]["counterfactual"]["mean_speed"][11] += 0.5
    golden.write_text(json.dumps(data))
    changed = _run(args, demo_cache)
    assert changed.returncode == 1 and "mean_speed[11]: expected" in changed.stderr


def test_the_same_report_in_another_process_with_another_hash_seed_and_with_other_files(
    tmp_path, demo_cache, shipped_runner
):
    alone = report_json(shipped_runner.run(STOPPED))
    env = {**os.environ, "PYTHONHASHSEED": "123", "XHGP_CACHE": str(demo_cache)}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "xhgp.cli",
            "cf",
            "run",
            str(IDENTITY),
            str(STOPPED),
            "--format",
            "json",
            "--no-figures",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    together = json.loads(proc.stdout)
    assert [r["name"] for r in together] == ["identity-edits", "stopped-vehicle-ahead"]
    assert together[1] == json.loads(json.dumps(alone))


def test_the_model_seed_of_the_file_and_of_the_command_line(tmp_path, shipped_runner):
    from runner.single.run import Runner

    seeded = tmp_path / "seeded.yaml"
    seeded.write_text(STOPPED.read_text().replace("model_seed: 0", "model_seed: 5"))
    a = shipped_runner.run(STOPPED)
    b = shipped_runner.run(seeded)
    assert (a.model_seed, b.model_seed) == (0, 5)
    assert b.samples[0].noise.seeds == (6, 7, 8)
    assert not (a.samples[0].factual.modes == b.samples[0].factual.modes).all()
    forced = Runner(shipped_runner.predictors, shipped_runner.provider, seed=0).run(seeded)
    assert (forced.samples[0].factual.modes == a.samples[0].factual.modes).all()


def test_keep_going_turns_a_variant_that_cannot_compile_into_a_failed_result(tmp_path, demo_cache):
    path = tmp_path / "sweep.yaml"
    path.write_text(
        (ROOT / "scenarios" / "robustness" / "one_lane_node_dropped.yaml")
        .read_text()
        .replace("extends: base.yaml", f"extends: {ROOT / 'scenarios' / 'robustness' / 'base.yaml'}")
        .replace("node: [8, 22, 42, 56]", "node: [8, 9999]")
    )
    strict = _run(["cf", "run", str(path), "--out", str(tmp_path / "a"), "--no-figures"], demo_cache)
    assert strict.returncode == 2 and "no lane node 9999" in strict.stderr and not (tmp_path / "a").exists()
    lenient = _run(
        ["cf", "run", str(path), "--out", str(tmp_path / "b"), "--no-figures", "--keep-going"], demo_cache
    )
    assert lenient.returncode == 1
    report = json.loads((tmp_path / "b" / "one-lane-node-dropped" / "report.json").read_text())
    validate_report(report)
    assert [v["status"] for v in report["variants"]] == ["ok", "failed"]
    assert "no lane node 9999" in report["variants"][1]["error"]
