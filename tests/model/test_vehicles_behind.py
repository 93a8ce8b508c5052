"""`silence_vehicles_behind`: a car behind the focal car sends no messages, so it changes no prediction."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from torch_geometric.loader import DataLoader

from tests import scene_builders as sb
from tests.model.batch_checks import assert_alone_as_in_a_batch
from xhgp.graph import build_heterograph
from xhgp.graph_schema import FOCAL_INDEX, V2L, V2V, VEHICLE
from xhgp.inference import predict_samples
from xhgp.model.config import ModelConfig
from xhgp.model.vehicles_behind import BEHIND_FOCAL_M, vehicles_behind_focal
from xhgp.model.xhgp import XHGP

SILENT = ModelConfig(samples_train=40, samples_eval=60, silence_vehicles_behind=True)


def _road(*agents):
    return sb.scene(sb.straight_road().lanes, agents)


def _behind(scene) -> list[bool]:
    g = build_heterograph(scene)
    graph = torch.zeros(g[VEHICLE].num_nodes, dtype=torch.long)
    return vehicles_behind_focal(g[VEHICLE].x, g[VEHICLE].mask, graph, torch.tensor([FOCAL_INDEX])).tolist()


def test_only_vehicles_beyond_the_margin_behind_the_focal_car_are_behind():
    scene = _road(
        sb.agent("behind same lane", 0.0, -15.0, speed=5),
        sb.agent("beside", 3.5, -2.0),
        sb.agent("just behind", 0.0, -BEHIND_FOCAL_M + 0.1),
        sb.agent("behind adjacent lane", 3.5, -9.0),
        sb.agent("ahead", 0.0, 20.0),
    )
    assert _behind(scene) == [False, True, False, False, True, False]  # vehicle 0 is the focal car


def test_behind_is_measured_from_each_graphs_own_focal_car():
    far = sb.focal()
    far = replace(far, history=far.history + np.array([0.0, -30.0, 0, 0, 0]))  # the focal car 30 m back
    graphs = [
        build_heterograph(_road(sb.agent("a", 0.0, -15.0))),
        build_heterograph(sb.scene(sb.straight_road().lanes, [sb.agent("a", 0.0, -15.0)], far)),
    ]
    batch = next(iter(DataLoader(graphs, batch_size=2)))
    focal = batch[VEHICLE].ptr[:-1] + FOCAL_INDEX
    behind = vehicles_behind_focal(batch[VEHICLE].x, batch[VEHICLE].mask, batch[VEHICLE].batch, focal)
    assert behind.tolist() == [False, True, False, False]  # in the second graph the car is 15 m ahead


def test_a_vehicle_never_observed_is_not_behind():
    scene = _road(sb.agent("lost", 0.0, -15.0))
    g = build_heterograph(scene)
    g[VEHICLE].mask[1] = False
    graph = torch.zeros(2, dtype=torch.long)
    assert not vehicles_behind_focal(g[VEHICLE].x, g[VEHICLE].mask, graph, torch.tensor([0]))[1]


def _predict(config, scenes):
    torch.manual_seed(0)
    model = XHGP(config).eval()
    return predict_samples(model, scenes, seed=4, batch_size=len(scenes))


def test_a_car_stopped_behind_changes_nothing_with_the_switch_and_something_without():
    factual = _road(sb.agent("ahead", 3.5, 25.0, speed=6))
    with_car_behind = _road(sb.agent("ahead", 3.5, 25.0, speed=6), sb.agent("stopped", 0.0, -15.0))
    silent = _predict(SILENT, [factual, with_car_behind])
    np.testing.assert_array_equal(silent[0].modes, silent[1].modes)
    np.testing.assert_array_equal(silent[0].probabilities, silent[1].probabilities)
    heard = _predict(replace(SILENT, silence_vehicles_behind=False), [factual, with_car_behind])
    assert not np.array_equal(heard[0].modes, heard[1].modes)


def test_a_car_stopped_ahead_is_still_heard():
    factual = _road()
    with_car_ahead = _road(sb.agent("stopped", 0.0, 25.0))
    silent = _predict(SILENT, [factual, with_car_ahead])
    assert not np.array_equal(silent[0].modes, silent[1].modes)


def test_silenced_edges_keep_their_places_and_report_attention_nought():
    scene = _road(sb.agent("stopped", 0.0, -15.0), sb.agent("ahead", 0.0, 25.0, speed=4))
    g = build_heterograph(scene)
    batch = next(iter(DataLoader([g], batch_size=1)))
    torch.manual_seed(0)
    out = XHGP(SILENT).eval()(batch, torch.Generator().manual_seed(0))
    for relation in (V2L, V2V):
        from_behind = g[relation].edge_index[0] == 1
        assert from_behind.any()
        for layer in out.attention:
            alpha = layer["object"][relation]
            assert alpha.shape[0] == g[relation].edge_index.shape[1]
            assert torch.all(alpha[from_behind] == 0)
            assert torch.all(alpha[~from_behind].sum(-1) > 0)


def test_a_prediction_with_the_switch_does_not_depend_on_its_batch():
    scenes = [
        _road(sb.agent("stopped", 0.0, -15.0)),
        _road(sb.agent("ahead", 0.0, 25.0, speed=4), sb.agent("behind", 3.5, -12.0, speed=7)),
        sb.t_junction(),
    ]
    torch.manual_seed(0)
    assert_alone_as_in_a_batch(XHGP(SILENT).eval(), scenes)


def test_a_fine_tune_may_turn_the_switch_on_and_keeps_every_weight():
    from xhgp.errors import UserError
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
    from xhgp.training.config import load_train_config
    from xhgp.training.train import _initial_weights

    shipped, _ = load_checkpoint(resolve_checkpoint("xhgp-town"))
    base = load_train_config(Path(__file__).resolve().parents[2] / "configs" / "yielding-finetune.yaml")
    cfg = replace(
        base,
        init_checkpoint="xhgp-town",
        init_decoder=True,
        model=replace(shipped.config, silence_vehicles_behind=True),
    )
    start = _initial_weights(cfg)
    assert start.keys() == shipped.state_dict().keys()
    assert all(torch.equal(start[k], v) for k, v in shipped.state_dict().items())
    other = replace(cfg, model=replace(cfg.model, hidden=16))
    with pytest.raises(UserError, match="hidden"):
        _initial_weights(other)
