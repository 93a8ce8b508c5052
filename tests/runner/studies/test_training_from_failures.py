"""`xhgp cf training-data` on the failure files of `xhgp cf search`: each failure's edits on its own train
sample, labelled by re-simulation; failures on the demo dataroot or a measured split refused, located, with
nothing written."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from runner.search.run_search import SearchRequest, search_file
from runner.studies.training_data import build_training_data
from runner.studies.training_inputs import training_spec
from xhgp.data.provider import SceneProvider
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.problems import ScenarioError

MOVING_MPS = (
    6.0  # a constant-velocity prediction of a car this fast drives through a car stopped 15-25 m ahead
)


def _scenario(path: Path, token: str, dataroot: Path | None) -> Path:
    scene = {"token": token, **({"dataroot": str(dataroot)} if dataroot else {})}
    doc = {
        "version": 1,
        "name": "stopped-car-train",
        "scene": scene,
        "seed": 7,
        "sweep": {"distance": {"uniform": {"low": 15, "high": 25}, "samples": 1}},
        "edits": [
            {
                "op": "insert_agent",
                "id": "stopped_car",
                "category": "vehicle.car",
                "placement": {"ahead_of": {"agent": "focal", "distance": "${distance} m", "along": "lane"}},
                "motion": {"stopped": True},
            }
        ],
        "expect": [
            {
                "name": "no likely mode drives through the stopped car",
                "quantity": "clearance",
                "agents": {"token": "stopped_car"},
                "min_probability": "10 %",
                "at_least": "0.5 m",
            }
        ],
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _moving_car(dataroot: Path, split: str) -> str:
    dataset = SceneProvider().dataset(dataroot)
    helper = dataset.extractor.helper
    for token in dataset.splits[split]:
        instance, sample = token.split("_")
        category = helper.get_sample_annotation(instance, sample)["category_name"]
        speed = float(np.nan_to_num(helper.get_velocity_for_agent(instance, sample)))
        if category == "vehicle.car" and speed > MOVING_MPS:
            return token
    raise AssertionError(f"the small town's {split} split has no car faster than {MOVING_MPS} m/s")


@pytest.fixture(scope="module")
def searched(small_town, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mined")
    token = _moving_car(small_town, "train")
    path = _scenario(tmp / "stopped-car-train.yaml", token, small_town)
    request = SearchRequest(budget=3, batch=3, seed=0, sampler="random")
    run = search_file(
        path, tmp / "search", ["physics:cv"], request, resimulate=False, figures=False, progress=False
    )
    return token, run, tmp


def test_each_failure_is_labelled_on_its_own_sample(searched):
    token, run, tmp = searched
    failures = run.outcomes[0].failures
    assert failures, "a constant-velocity car drives through a car stopped 15-25 m ahead"
    result = build_training_data(tmp / "search", tmp / "data", progress=False)  # the search's output folder
    assert result.samples == 1 and result.total == len(failures), (result.made, result.refused)
    with gzip.open(tmp / "data" / "entries" / f"{token}.json.gz", "rt") as f:
        entry = json.load(f)
    assert sorted(entry) == sorted(f"stopped-car-train/{e.variant}" for e in failures)
    factual = SceneProvider().dataset(Path(run.file.source.data["scene"]["dataroot"])).scene(token)
    for item in entry.values():
        scene = Scene.from_json(item["scene"])
        assert "stopped_car" in {a.instance_token for a in scene.agents}
        travelled, recorded = np.hypot(*scene.focal.future[-1]), np.hypot(*factual.focal.future[-1])
        assert travelled < recorded - 1.0  # the re-simulated car slows for the car stopped in its way
    files = sorted((tmp / "search" / "failures").glob("*.yaml"))
    again = build_training_data(files, tmp / "data", progress=False)  # the files themselves: the same inputs
    assert again.evaluated == 0 and again.made == result.made


def test_failures_on_the_demo_or_a_measured_split_are_refused_where_they_say_so(small_town, tmp_path):
    demo = _scenario(tmp_path / "demo.yaml", "0123abcd_4567ef89", None)
    with pytest.raises(ScenarioError, match="never made from the demo dataroot") as demo_error:
        training_spec([demo])
    assert demo_error.value.problems[0].file == str(demo) and demo_error.value.problems[0].line > 0
    val = _scenario(tmp_path / "val.yaml", _moving_car(small_town, "val"), small_town)
    with pytest.raises(ScenarioError, match="is in split val") as val_error:
        training_spec([val])
    problem = val_error.value.problems[0]
    assert problem.file == str(val) and problem.line > 0
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="no failure files"):
        training_spec([tmp_path / "empty"])


def test_the_command_refuses_a_study_file_among_failure_files_and_writes_nothing(
    searched, tmp_path, demo_cache
):
    from tests.test_cli import _run

    _, _, tmp = searched
    study = tmp_path / "study.yaml"
    study.write_text(
        yaml.safe_dump(
            {
                "version": 1,
                "name": "s",
                "samples": {"split": "train"},
                "scenarios": [{"name": "a", "file": "x"}],
            }
        )
    )
    failure = sorted((tmp / "search" / "failures").glob("*.yaml"))[0]
    out = tmp_path / "out"
    proc = _run(["cf", "training-data", str(failure), str(study), "--out", str(out)], demo_cache)
    assert proc.returncode == 2 and "is a study file" in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_study_searchs_folder_gives_every_samples_failures(small_town, tmp_path):
    from runner.search.study_search import search_study

    doc = yaml.safe_load(_scenario(tmp_path / "s.yaml", "0123abcd_4567ef89", None).read_text())
    scenario = {k: v for k, v in doc.items() if k not in ("version", "name", "scene")}
    study = tmp_path / "study.yaml"
    study.write_text(
        yaml.safe_dump(
            {
                "version": 1,
                "name": "mined-over-samples",
                "samples": {
                    "dataroot": str(small_town),
                    "split": "train",
                    "category": "vehicle.car",
                    "min_speed": f"{MOVING_MPS} m/s",
                    "limit": 2,
                },
                "scenarios": [{"name": "stopped", "scenario": scenario}],
            },
            sort_keys=False,
        )
    )
    run = search_study(
        study,
        tmp_path / "search",
        ["physics:cv"],
        SearchRequest(budget=2, batch=2, sampler="random"),
        resimulate=False,
        progress=False,
        figures=False,
    )
    failing = {o.token for o in run.outcomes if o.failures}
    assert failing, "constant velocity drives through a car stopped 15-25 m ahead"
    result = build_training_data(tmp_path / "search", tmp_path / "data", progress=False)
    assert result.samples == len(failing) and result.total == sum(o.failures for o in run.outcomes)
