"""Training: logs and checkpoints, resume after an interruption, safe loading, clear config errors; eval."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from xhgp.errors import UserError
from xhgp.model.checkpoint import load_checkpoint, save_checkpoint
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP
from xhgp.training.augment import flip_horizontal
from xhgp.training.config import TrainConfig, load_train_config
from xhgp.training.evaluate import evaluate, table_markdown
from xhgp.training.train import train

ROOT = Path(__file__).resolve().parents[2]
QUICK = TrainConfig(
    train_split="mini_train",
    val_split="mini_val",
    limit_train=32,
    limit_val=16,
    epochs=2,
    batch_size=16,
    workers=1,
    model=ModelConfig(samples_train=16, samples_eval=24),
)


def test_a_damaged_machine_record_is_replaced_not_fatal(tmp_path):
    from xhgp.training.machine import record_machine

    (tmp_path / "machine.json").write_text("{not json")
    record_machine(tmp_path)
    record_machine(tmp_path)
    assert len(json.loads((tmp_path / "machine.json").read_text())) == 2


def test_a_short_run_logs_checkpoints_and_resumes(demo_cache, tmp_path):
    one = replace(QUICK, epochs=1)
    train(one, tmp_path, progress=False)
    assert {p.name for p in tmp_path.iterdir()} >= {"last.pt", "best.pt", "log.csv", "log.json", "curves.png"}
    rows = json.loads((tmp_path / "log.json").read_text())
    assert [r["epoch"] for r in rows] == [1] and rows[0]["val_minADE_5"] > 0
    train(QUICK, tmp_path, progress=False)  # the same run directory: resumes at epoch 2
    rows = json.loads((tmp_path / "log.json").read_text())
    assert [r["epoch"] for r in rows] == [1, 2]
    starts = json.loads((tmp_path / "machine.json").read_text())  # one record per start
    assert len(starts) == 2 and starts[0]["cpu"] and starts[0]["torch"] == torch.__version__
    assert starts[0]["aten_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    model, record = load_checkpoint(tmp_path / "last.pt", QUICK.model)
    assert record["epoch"] == 1 and isinstance(model, XHGP)


def test_checkpoints_load_safely_and_refuse_another_config(tmp_path):
    model = XHGP(ModelConfig(samples_train=16))
    save_checkpoint(tmp_path / "m.pt", model, epoch=0)
    loaded, _ = load_checkpoint(tmp_path / "m.pt")
    for a, b in zip(model.state_dict().values(), loaded.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    with pytest.raises(UserError, match="another config"):
        load_checkpoint(tmp_path / "m.pt", ModelConfig(hidden=64))
    (tmp_path / "bad.pt").write_bytes(b"garbage")
    with pytest.raises(UserError, match="unreadable"):
        load_checkpoint(tmp_path / "bad.pt")
    torch.save(
        {"format": 1, "model_config": {"hidden": 32}, "state_dict": {}, "obj": object()},
        tmp_path / "pickle.pt",
    )
    with pytest.raises(UserError, match="unreadable or not a plain checkpoint"):
        load_checkpoint(tmp_path / "pickle.pt")  # weights_only refuses arbitrary objects


def test_config_errors_name_the_key(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("epochs: 3\nlr: fast\n")
    with pytest.raises(UserError, match="lr must be a number"):
        load_train_config(path)
    path.write_text("epoch: 3\n")
    with pytest.raises(UserError, match="did you mean epochs"):
        load_train_config(path)
    path.write_text("model: {hiden: 8}\n")
    with pytest.raises(
        UserError,
        match=r"c\.yaml:1:9: error: model\.hiden: unknown key 'model\.hiden' \(did you mean hidden\?\)",
    ):
        load_train_config(path)
    path.write_text("model: {path_heads: 5}\n")
    with pytest.raises(
        UserError, match=r"error: model: path_attention \(128\) must be a multiple of path_heads \(5\)"
    ) as refused:
        load_train_config(path)
    assert "model: model:" not in str(refused.value)  # the section is named once
    path.write_text("model: {samples_train: 4, probabilities: rank}\n")
    with pytest.raises(UserError, match=r"samples_train \(4\) must be at least modes"):
        load_train_config(path)
    path.write_text("model: {samples_train: 20, probabilities: best}\n")
    with pytest.raises(UserError, match=r"c\.yaml:1:.*model\.probabilities must be one of fraction, rank"):
        load_train_config(path)
    path.write_text("model: {hidden: 16}\nepochs: 2\n")
    assert load_train_config(path).model.hidden == 16


def test_a_run_refused_for_its_dataroot_leaves_no_empty_folder(demo_cache, tmp_path):
    with pytest.raises(UserError):
        train(replace(QUICK, dataroot=str(tmp_path / "no-such-town")), tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("epochs: 0\n", r"c\.yaml:1:1: error: epochs: epochs must be at least 1, found 0"),
        ("epochs: -1\n", "epochs must be at least 1, found -1"),
        ("lr: .nan\n", "lr must be a finite number, found nan"),
        ("lr: -1\n", "lr must be above 0, found -1"),
        ("batch_size: 0\n", "batch_size must be at least 1, found 0"),
        ("limit_train: -5\n", "limit_train must be at least 0, found -5"),
        ("limit_val: 2.5\n", "limit_val must be a whole number"),
        ("flip_probability: 1.5\n", "flip_probability must be at most 1"),
        ("epochs: 3\nlr: 0.1\nepochs: 4\n", r"c\.yaml:3:1: .*duplicate key 'epochs'"),
        ("model: {decoder: idm}\n", "model.decoder must be one of latent, car_following"),
        ("augment: {lane_dropout: 2}\n", "augment.lane_dropout must be at most 1"),
        ('dataroot: "data/x\\n"\n', "dataroot holds a control character"),
        ("init_checkpoint: " + "x" * 300 + "\n", "a file or folder name of 300 characters; the limit is 255"),
        ("- epochs\n", "the file must be a mapping of keys, found list"),
    ],
)
def test_every_number_is_in_range_and_every_problem_located(tmp_path, text, message):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(UserError, match=message):
        load_train_config(path)


def test_all_the_problems_of_a_config_come_at_once_and_unreadable_files_are_one_error(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("epochs: 0\nlr: -1\nbatch_size: 0\n")
    with pytest.raises(UserError, match="3 error") as caught:
        load_train_config(path)
    assert [line.split(":")[1] for line in str(caught.value).splitlines()[:3]] == ["1", "2", "3"]
    path.write_bytes(b"epochs: 3\nlr: \xff\n")
    with pytest.raises(UserError, match=r"c\.yaml:2:5: .*byte 0xff is not UTF-8"):
        load_train_config(path)
    path.write_text("model: " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(UserError, match="nest"):
        load_train_config(path)
    with pytest.raises(UserError, match="not a regular file \\(a folder\\)"):
        load_train_config(tmp_path)
    with pytest.raises(UserError, match="file not found"):
        load_train_config(tmp_path / "missing.yaml")


def test_the_published_schema_is_the_one_the_dataclasses_make_and_accepts_every_shipped_config():
    import jsonschema
    import yaml

    from xhgp.training.config import SCHEMA_FILE, train_config_schema

    assert json.loads(SCHEMA_FILE.read_text()) == train_config_schema(), "run python -m xhgp.training.config"
    for path in sorted((ROOT / "configs").rglob("*.yaml")):
        jsonschema.validate(yaml.safe_load(path.read_text()), train_config_schema())
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"epochs": 0}, train_config_schema())


def test_a_fine_tune_starts_from_the_init_checkpoints_weights(demo_cache, tmp_path):
    torch.manual_seed(123)  # weights that a fresh model of the run's seed would not have
    start = XHGP(QUICK.model)
    save_checkpoint(tmp_path / "start.pt", start, epoch=0)
    frozen = replace(QUICK, epochs=1, lr=0.0, init_checkpoint=str(tmp_path / "start.pt"))
    train(frozen, tmp_path / "fine", progress=False)  # lr 0: the weights stay where they started
    tuned, _ = load_checkpoint(tmp_path / "fine" / "best.pt", QUICK.model)
    for name, value in start.state_dict().items():
        assert torch.equal(tuned.state_dict()[name], value), name
    train(replace(frozen, init_checkpoint=None), tmp_path / "fresh", progress=False)
    fresh, _ = load_checkpoint(tmp_path / "fresh" / "best.pt", QUICK.model)
    assert not all(torch.equal(fresh.state_dict()[k], v) for k, v in start.state_dict().items())

    other = XHGP(replace(QUICK.model, hidden=16))
    save_checkpoint(tmp_path / "other.pt", other, epoch=0)
    with pytest.raises(UserError, match="another config"):
        train(replace(frozen, init_checkpoint=str(tmp_path / "other.pt")), tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()  # refused before anything is written
    path = tmp_path / "c.yaml"
    path.write_text("init_checkpoint: 3\n")
    with pytest.raises(UserError, match="init_checkpoint must be a checkpoint file or name"):
        load_train_config(path)


def test_flip_mirrors_x_lane_yaw_yaw_rate_and_future():
    from torch_geometric.loader import DataLoader

    from tests import scene_builders as sb
    from xhgp.graph import build_heterograph

    scene = sb.scene(sb.t_junction().lanes, [sb.agent("a", 3, 10, speed=4, heading=0.3)])
    batch = next(iter(DataLoader([build_heterograph(scene)], batch_size=1)))
    flipped = flip_horizontal(batch, 1.0, torch.Generator().manual_seed(0))
    lanes, lanes_f = batch["lane"].x.view(-1, 20, 7), flipped["lane"].x.view(-1, 20, 7)
    torch.testing.assert_close(lanes_f[..., 0], -lanes[..., 0])
    torch.testing.assert_close(lanes_f[..., 1], lanes[..., 1])
    torch.testing.assert_close(lanes_f[..., 2], -lanes[..., 2])
    torch.testing.assert_close(flipped.y[..., 0], -batch.y[..., 0])
    assert torch.equal(flip_horizontal(batch, 0.0, torch.Generator()).y, batch.y)


def test_a_pair_is_mirrored_together():
    from torch_geometric.data import Batch
    from torch_geometric.loader import DataLoader

    from tests import scene_builders as sb
    from xhgp.graph import build_heterograph

    graphs = [build_heterograph(sb.scene(sb.t_junction().lanes, [], focal_agent=sb.focal(v))) for v in (4, 8)]
    batch = next(iter(DataLoader(graphs * 2, batch_size=4)))  # two factuals, then the same as counterfactuals
    seen = set()
    for seed in range(8):
        flipped = flip_horizontal(batch, 0.5, torch.Generator().manual_seed(seed), pairs=2)
        mirrored = (flipped["lane"].x != batch["lane"].x).any(1)  # [N] a lane node mirrored
        per_graph = [bool(mirrored[flipped["lane"].batch == g].any()) for g in range(4)]
        assert per_graph[:2] == per_graph[2:]
        seen.update(per_graph)
    assert seen == {True, False}  # some pairs mirrored, some not
    with pytest.raises(ValueError, match="pairs"):
        flip_horizontal(Batch.from_data_list(graphs), 0.5, torch.Generator(), pairs=2)


def test_a_counterfactual_that_is_its_factual_costs_the_paired_loss_nothing():
    """Common random numbers: the pair's two graphs draw the same samples, so an edit that changes nothing
    predicts no change; drawn independently, sampling noise alone costs the loss."""
    from torch_geometric.loader import DataLoader

    from tests import scene_builders as sb
    from xhgp.graph import build_heterograph
    from xhgp.model.paired_loss import paired_change_loss
    from xhgp.model.streams import SampleStreams
    from xhgp.training import train as training

    torch.manual_seed(0)
    model = XHGP(ModelConfig(samples_train=16)).train()
    scenes = [sb.scene(sb.t_junction().lanes, [sb.agent("a", 3, 10 + d, speed=4)]) for d in (0, 8)]
    batch = next(iter(DataLoader([build_heterograph(s) for s in scenes] * 2, batch_size=4)))
    batch.pairs = 2
    state = training._RunState(model, None, None, torch.Generator().manual_seed(3), [], {}, 0)
    cfg = TrainConfig(paired_weight=1.0, flip_probability=0.5)
    loss, parts = training._paired_step(cfg, model, state, batch, "cpu")
    assert loss.item() == 0.0 and parts["paired"] == 0.0
    independent = model(batch, SampleStreams.spawn(torch.Generator().manual_seed(3), 4))
    assert paired_change_loss(independent.trajectories, batch.y, 2).item() > 0.0


def test_eval_uses_the_devkit_metrics_and_baselines(demo_nusc, tmp_path):
    model = XHGP(ModelConfig(samples_eval=24))
    table = evaluate(model, demo_nusc, "mini_val", limit=12, submission=tmp_path / "sub.json", progress=False)
    assert table["tokens"] == 12
    for name in ("model", "ConstantVelocityHeading", "PhysicsOracle"):
        row = table[name]
        assert 0 <= row["MissRate_10"] <= 1 and row["minADE_10"] <= row["minADE_5"] + 1e-9
        assert row["moving_samples"] == table["model"]["moving_samples"] > 0
        assert 0 <= row["stop_probability"] <= 1 and 0 <= row["top_mode_stops"] <= 1
        assert 0 <= row["stopping_brier"] <= 1
        assert row["stopping_recorded"] == table["model"]["stopping_recorded"]  # one truth for all three
    assert abs(table["PhysicsOracle"]["top_speed_error"]) < 1.0  # it extrapolates the speed it saw
    for row in (table[name] for name in ("model", "ConstantVelocityHeading", "PhysicsOracle")):
        assert row["minADE_5_trimmed"] <= row["minADE_5"] + 1e-9 and row["minADE_5_median"] > 0
    assert "| mean | median | mean without the worst 1 % |" in table_markdown(table)
    assert "False stops, on the" in table_markdown(table) and "Stopping, on all 12" in table_markdown(table)
    assert table["PhysicsOracle"]["minADE_5"] <= table["ConstantVelocityHeading"]["minADE_5"] + 1e-9
    sub = json.loads((tmp_path / "sub.json").read_text())
    assert len(sub) == 12 and len(sub[0]["prediction"]) == 10 and len(sub[0]["prediction"][0]) == 12


def test_the_off_lane_term_is_trained_on_and_logged(demo_cache, tmp_path):
    lanes_hidden = replace(QUICK.augment, lane_dropout=1.0, lane_recall_min=0.5)
    run = replace(QUICK, epochs=1, off_lane_weight=2.0, off_lane_margin_m=0.0, augment=lanes_hidden)
    train(run, tmp_path, progress=False)
    row = json.loads((tmp_path / "log.json").read_text())[0]
    assert row["train_off_lane"] > 0.0  # at margin 0 every sampled point off a lane pose counts
    train(replace(QUICK, epochs=1), tmp_path / "plain", progress=False)
    assert json.loads((tmp_path / "plain" / "log.json").read_text())[0]["train_off_lane"] == 0.0


def test_a_step_with_a_non_finite_loss_is_skipped_not_taken(demo_cache, tmp_path, monkeypatch):
    import xhgp.training.train as training

    calls = []
    original = training.training_loss

    def sometimes_nan(out, batch, *weights, **options):
        loss, parts = original(out, batch, *weights, **options)
        calls.append(1)
        return (loss * float("nan"), parts) if len(calls) == 1 else (loss, parts)

    monkeypatch.setattr(training, "training_loss", sometimes_nan)
    train(replace(QUICK, epochs=1), tmp_path, progress=False)
    rows = json.loads((tmp_path / "log.json").read_text())
    assert rows[0]["skipped_steps"] == 1
    model, _ = load_checkpoint(tmp_path / "last.pt", QUICK.model)
    assert all(torch.isfinite(p).all() for p in model.parameters())  # the NaN step never reached the weights


def test_extra_dataroots_add_their_train_split_and_validation_stays_on_the_main_town(
    demo_cache, demo_nusc, small_town, tmp_path
):
    from xhgp.training.train import Ranks, _loader

    cfg = replace(QUICK, extra_dataroots=(str(small_town),))
    train_loader = _loader(demo_nusc, "mini_train", 8, cfg, True, False, Ranks())
    demo_part, town_part = (source.split for source in train_loader.dataset.samples.sources)
    assert len(demo_part) == len(town_part) == 8
    assert set(demo_part.tokens).isdisjoint(town_part.tokens)
    val_loader = _loader(demo_nusc, "mini_val", 8, cfg, False, False, Ranks())
    assert len(val_loader.dataset) == 8
    path = tmp_path / "c.yaml"
    path.write_text("extra_dataroots: [data/town-grid3x4, data/other]\n")
    assert load_train_config(path).extra_dataroots == ("data/town-grid3x4", "data/other")


@pytest.mark.parametrize(
    "path",
    sorted(str(p.relative_to(ROOT)) for p in (ROOT / "configs").rglob("*.yaml")),
)
def test_every_shipped_training_config_loads(path):
    cfg = load_train_config(ROOT / path)
    assert cfg.epochs > 0 and cfg.model.modes == 10
    assert "heldout" not in " ".join(cfg.extra_dataroots)  # the held-out layout is only measured on
