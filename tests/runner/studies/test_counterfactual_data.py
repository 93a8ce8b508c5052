"""Counterfactual training data (`xhgp cf training-data`): world edits on a town's train samples, each
labelled with the re-simulated focal future; cached, resumable, keyed by its inputs, never built from a
measured split, and read by training beside the factual split."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from dsl.compiler import compile_on
from runner.ground_truth import SIMULATED, ground_truths
from runner.studies.training_data import (
    SEPARATOR,
    CounterfactualWorker,
    DataArgs,
    build_training_data,
    labelled,
)
from xhgp.constants import FUTURE_FRAMES
from xhgp.data.scene import Scene
from xhgp.data.traversal import ground_truth_traversal
from xhgp.errors import UserError
from xhgp.graph_schema import VEHICLE
from xhgp.model.checkpoint import load_checkpoint
from xhgp.packed_graphs import PackedSplit
from xhgp.training.config import TrainConfig, load_train_config
from xhgp.training.train import counterfactual_split

LIMIT = 6


def _study(tmp_path: Path, town: Path, split: str = "train", name: str = "cf-train", **samples) -> Path:
    doc = {
        "version": 1,
        "name": name,
        "samples": {"dataroot": str(town), "split": split, "limit": LIMIT, **samples},
        "model_seed": 3,
        "scenarios": [
            {
                "name": "stopped_ahead",
                "scenario": {
                    "edits": [
                        {
                            "op": "insert_agent",
                            "id": "stopped_car",
                            "category": "vehicle.car",
                            "placement": {
                                "ahead_of": {"agent": "focal", "distance": "25 m", "along": "lane"}
                            },
                            "motion": {"stopped": True},
                        }
                    ]
                },
            },
            {
                "name": "remove_nearest",
                "scenario": {
                    "edits": [{"op": "remove_agents", "agents": {"category": "vehicle.*", "nearest": 1}}]
                },
            },
            {"name": "perceived_only", "scenario": {"edits": [{"op": "lane_recall", "recall": 0.5}]}},
        ],
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def built(small_town, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cfdata")
    study = _study(tmp, small_town)
    result = build_training_data(study, tmp / "out", progress=False)
    return study, tmp / "out", result


def test_every_selected_sample_has_an_entry_and_every_attempt_is_counted(built):
    _, out, result = built
    assert result.samples == LIMIT == result.evaluated
    assert len(list((out / "entries").glob("*.json.gz"))) == LIMIT
    assert result.total > 0
    attempts = sum(result.made.values()) + sum(sum(r.values()) for r in result.refused.values())
    assert attempts == 3 * LIMIT  # every variant on every sample: made or refused with a reason
    perception = [v for v in result.refused if v.startswith("perceived_only/")]
    assert perception and sum(result.refused[perception[0]].values()) == LIMIT
    assert "perception" in next(iter(result.refused[perception[0]]))  # not a world edit: refused, said why
    summary = json.loads((out / "summary.json").read_text())
    assert summary["total"] == result.total and summary["made"] == result.made


def test_the_labels_are_the_re_simulated_futures_with_their_traversal(built, small_town):
    study, out, _ = built
    worker = CounterfactualWorker(DataArgs((str(study),)))
    try:
        token = worker.dataset.splits["train"][0]
        base = worker.dataset.scene(token)
        vid, variant = worker.spec.variants[0]
        compiled = compile_on(variant, base, worker.dataset)
        truth = ground_truths([compiled], {worker.root: worker.bundle}, {worker.root: worker.resim})[0]
    finally:
        worker.close()
    assert truth.source == SIMULATED
    with gzip.open(out / "entries" / f"{token}.json.gz", "rt") as f:
        entry = json.load(f)[vid]
    scene = Scene.from_json(entry["scene"])
    np.testing.assert_allclose(scene.focal.future, truth.future, atol=1e-9)
    assert not np.allclose(scene.focal.future, base.focal.future)  # a car stopped ahead changes the future
    assert scene.traversal == ground_truth_traversal(scene.lanes, scene.focal.future, scene.extent)
    assert "stopped_car" in {a.instance_token for a in scene.agents}
    stopped = np.asarray(entry["agent_futures"]["stopped_car"])
    assert stopped.shape == (FUTURE_FRAMES, 2)
    assert np.ptp(stopped, axis=0).max() < 0.05  # a stopped agent stays put
    relabelled = labelled(compiled.scene, truth.future)
    assert relabelled.focal.future is not compiled.scene.focal.future


def test_the_packed_file_trains_beside_the_split(built, small_town):
    _, out, result = built
    data = PackedSplit(out)
    assert len(data) == result.total
    assert all(SEPARATOR in t for t in data.tokens)
    graph = data[0]
    assert graph[VEHICLE].future.shape == (graph[VEHICLE].x.shape[0], FUTURE_FRAMES, 2)
    assert np.isnan(graph[VEHICLE].future[0].numpy()).all()  # the focal agent's future is the label y
    nusc = type("N", (), {"dataroot": str(small_town)})()
    assert len(counterfactual_split(str(out), nusc, TrainConfig())) == result.total
    other = type("N", (), {"dataroot": "/somewhere/else"})()
    with pytest.raises(UserError, match="was made from"):
        counterfactual_split(str(out), other, TrainConfig())


def test_a_second_run_does_no_work_and_resumes_a_lost_entry(built):
    study, out, first = built
    again = build_training_data(study, out, progress=False)
    assert again.evaluated == 0 and again.made == first.made
    lost = sorted((out / "entries").glob("*.json.gz"))[0]
    lost.write_bytes(b"not gzip")  # a damaged entry is done again, by two worker processes
    resumed = build_training_data(study, out, workers=2, progress=False)
    assert resumed.evaluated == 1 and resumed.made == first.made


def test_measured_splits_and_other_inputs_are_refused(small_town, tmp_path, built, demo_root):
    _, out, _ = built
    with pytest.raises(UserError, match="is the demo dataroot"):
        build_training_data(
            _study(tmp_path, demo_root, split="mini_train"), tmp_path / "demo", progress=False
        )
    assert not (tmp_path / "demo").exists()
    for split in ("val", "train_val", "mini_val"):
        with pytest.raises(UserError, match="never built"):
            build_training_data(_study(tmp_path, small_town, split=split), tmp_path / split, progress=False)
    with pytest.raises(UserError, match="other inputs"):
        build_training_data(_study(tmp_path, small_town, every=2), out, progress=False)


def test_a_training_config_names_the_folders(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("counterfactual_data: data/cf\ninteraction_weight: 0.5\n")
    cfg = load_train_config(path)
    assert cfg.counterfactual_data == ("data/cf",) and cfg.interaction_weight == 0.5
    path.write_text("counterfactual_data: [1, 2]\n")
    with pytest.raises(UserError, match="counterfactual_data must be a folder"):
        load_train_config(path)


def test_the_shipped_training_study_validates_and_names_the_train_split():
    from dsl.study_file import load_study

    spec = load_study(Path(__file__).resolve().parents[3] / "scenarios" / "training" / "counterfactuals.yaml")
    assert spec.samples.split == "train" and Path(spec.dataroot).name == "town-train"
    assert {s.name for s in spec.scenarios} == {
        "stopped_ahead",
        "slower_ahead",
        "remove_leader",
        "pedestrian_crossing",
        "remove_nearby",
    }
    distances = [v.params["distance"] for v in spec.scenarios[0].variants]
    assert len(distances) == 6 and all(8 <= d <= 45 for d in distances)


def test_each_counterfactual_pairs_with_its_factual_sample_and_the_paired_loss_trains(
    built, small_town, small_nusc, tmp_path, demo_cache
):
    from dataclasses import replace

    from torch_geometric.data import Batch

    from tests.graph.test_graph_batch import assert_same_batch
    from xhgp.model.config import ModelConfig
    from xhgp.packed_graphs import extract_and_pack, load_split
    from xhgp.training.paired import CounterfactualPairs
    from xhgp.training.train import train

    _, out, result = built
    extract_and_pack(small_nusc, "train", workers=1, progress=False)
    factual = load_split(small_nusc, "train")
    cf = PackedSplit(out)
    pairs = CounterfactualPairs(factual, [cf])
    assert len(pairs) == result.total  # every counterfactual of the train split has its factual sample
    batch = pairs.batch([0, 1])
    expected = Batch.from_data_list([pairs[0][0], pairs[1][0], pairs[0][1], pairs[1][1]])
    expected.pairs = 2
    assert_same_batch(batch, expected)
    assert batch.pairs == 2 and batch.num_graphs == 4
    assert batch.token[2].endswith(SEPARATOR + batch.token[0])  # factuals first, their counterfactuals after
    assert batch.token[3].endswith(SEPARATOR + batch.token[1])

    cfg = TrainConfig(
        dataroot=str(small_town),
        version="v1.0-trainval",
        train_split="train",
        val_split="train_val",
        limit_val=4,
        epochs=1,
        batch_size=4,
        workers=1,
        counterfactual_data=(str(out),),
        paired_weight=1.0,
        paired_overlap_weight=1.0,
        pairs_per_step=2,
        model=ModelConfig(samples_train=12, samples_eval=12, decoder="car_following"),
    )
    train(cfg, tmp_path / "paired", progress=False)
    row = json.loads((tmp_path / "paired" / "log.json").read_text())[0]
    assert row["train_paired"] > 0.0 and row["train_overlap"] >= 0.0
    with pytest.raises(UserError, match="need counterfactual_data"):
        train(replace(cfg, counterfactual_data=()), tmp_path / "unpaired", progress=False)

    # with a stop head the paired loss reads the modes' probabilities: of the losses here, it alone trains
    # the head (min-ADE trains the decoder beside it; the head's own stop loss is off)
    calibrated = replace(cfg.model, decoder="yielding", stop_calibration=True)
    heads = {}
    for weight in (0.0, 1.0):
        run = tmp_path / f"stop-head-paired-{weight:g}"
        parts = dict(train_only=("stop_head", "decoder"), bc_weight=0.0, paired_overlap_weight=0.0)
        train(replace(cfg, model=calibrated, paired_weight=weight, **parts), run, progress=False)
        model, _ = load_checkpoint(run / "last.pt")
        heads[weight] = torch.cat([p.flatten() for p in model.stop_head.parameters()])
    assert not torch.equal(heads[0.0], heads[1.0])
