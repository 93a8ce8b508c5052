"""A damaged dataset is one clear line naming the file, exit 2, never a traceback."""

from __future__ import annotations

import os
import shutil

import pytest

from tests.test_cli import _run


@pytest.fixture()
def copy_of_demo(demo_root, tmp_path):
    root = tmp_path / "root"
    shutil.copytree(demo_root, root)
    return root


@pytest.mark.parametrize(
    ("damage", "command", "message"),
    [
        (lambda r: (r / "v1.0-mini" / "instance.json").write_text("{}"), "show", "instance.json holds dict"),
        (
            lambda r: (r / "v1.0-mini" / "sample.json").write_text('[{"tok'),
            "show",
            "sample.json is not valid JSON",
        ),
        (
            lambda r: os.remove(r / "maps" / "expansion" / "singapore-onenorth.json"),
            "show",
            "singapore-onenorth.json is missing",
        ),
        (
            lambda r: (r / "maps" / "expansion" / "singapore-onenorth.json").write_text(
                '{"version": "1.3", "polygon'
            ),
            "show",
            "singapore-onenorth.json is unreadable",
        ),
        (
            lambda r: os.remove(r / "maps" / "prediction" / "prediction_scenes.json"),
            "extract",
            "has no maps/prediction/prediction_scenes.json",
        ),
        (
            lambda r: os.remove(r / "maps" / "prediction" / "prediction_scenes.json"),
            "eval",
            "has no maps/prediction/prediction_scenes.json",
        ),
    ],
)
def test_damaged_files_are_named(damage, command, message, copy_of_demo, demo_cache, tmp_path):
    damage(copy_of_demo)
    args = {
        "show": ["show", "--out", str(tmp_path / "s.png")],
        "extract": ["extract", "--split", "mini_val", "--quiet", "--out", str(tmp_path / "cache")],
        "eval": ["eval", "--split", "mini_val", "--quiet", "--limit", "4"],
    }[command]
    proc = _run([*args, "--dataroot", str(copy_of_demo)], demo_cache)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_an_empty_dataroot_says_it_holds_no_tables(demo_cache, tmp_path):
    proc = _run(["show", "--dataroot", str(tmp_path)], demo_cache)
    assert proc.returncode == 2 and "holds no nuScenes tables" in proc.stderr


@pytest.mark.parametrize("dataroot", ["a\x00b", "x" * 300])
def test_odd_paths_are_clear_errors(dataroot, demo_cache):
    proc = _run(["show", "--dataroot", dataroot], demo_cache)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
