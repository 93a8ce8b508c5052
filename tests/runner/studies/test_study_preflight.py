"""What a study needs from outside its file - its checkpoint, dataroot and tokens - is checked by `cf check`
and before a study starts, located at its key; a refused study leaves no folder and no lock behind."""

from __future__ import annotations

import pytest

from runner.studies.study import run_study
from tests.runner.studies.test_study import small_study
from tests.test_cli import _run
from xhgp.problems import ScenarioError


@pytest.mark.parametrize(
    ("old", "new", "where"),
    [
        ("version: 1\n", "version: 1\ncheckpoint: missing.pt\n", ":2:1: error: checkpoint: no checkpoint at"),
        (
            "split: mini_train,",
            "split: mini_train, dataroot: nowhere,",
            "error: samples.dataroot: cannot open",
        ),
        (
            "split: mini_train,",
            "split: mini_train, tokens: [abc_def],",
            "samples.tokens[0]: token 'abc_def' is not in",
        ),
    ],
)
def test_what_a_study_needs_is_located_by_cf_check_and_refused_before_work(
    tmp_path, demo_cache, old, new, where
):
    study = small_study(tmp_path)
    study.write_text(study.read_text().replace(old, new, 1))
    checked = _run(["cf", "check", str(study)], demo_cache)
    assert checked.returncode == 2 and where in checked.stderr and "ok" not in checked.stdout, checked.stderr
    out = tmp_path / "out"
    refused = _run(["cf", "study", str(study), "--out", str(out), "--quiet"], demo_cache)
    assert refused.returncode == 2 and where in refused.stderr
    assert not out.exists()  # no empty folder, no lock file
    with pytest.raises(ScenarioError, match=r"small\.yaml"):
        run_study(study, out, progress=False)


def test_a_finished_study_leaves_no_lock_file(tmp_path, demo_cache):
    out = tmp_path / "out"
    run_study(small_study(tmp_path, limit=1), out, progress=False)
    assert (out / "results.sqlite").is_file() and not (out / ".xhgp-lock").exists()


@pytest.mark.parametrize("command", [["cf", "faithfulness"], ["cf", "training-data"]])
def test_the_other_study_commands_locate_the_same_problems(tmp_path, demo_cache, command):
    study = small_study(tmp_path)
    study.write_text(
        study.read_text().replace("split: mini_train,", "split: mini_train, tokens: [abc_def],", 1)
    )
    refused = _run([*command, str(study), "--out", str(tmp_path / "out")], demo_cache)
    assert refused.returncode == 2 and "samples.tokens[0]: token 'abc_def' is not in" in refused.stderr
    assert not (tmp_path / "out").exists()
