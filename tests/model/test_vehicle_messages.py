"""The rules of `vehicle_messages`: a car behind the focal car sends no messages, so it changes no prediction
(`silence_vehicles_behind`); a vehicle joins only the lanes it is on (`vehicles_join_own_lanes`); a vehicle
standing on no lane the focal car can reach sends no vehicle-to-vehicle message
(`silence_standing_vehicles_aside`)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from torch_geometric.loader import DataLoader

from tests import scene_builders as sb
from tests.model.batch_checks import assert_alone_as_in_a_batch
from xhgp.data.scene import Traversal
from xhgp.data.traversal import initial_nodes
from xhgp.graph import build_heterograph
from xhgp.graph_schema import FOCAL_INDEX, LANE, LANE_SHAPE, PROX, SUCC, V2L, V2V, VEHICLE
from xhgp.inference import predict_samples
from xhgp.inference.predict import InferenceInput
from xhgp.model.config import ModelConfig
from xhgp.model.sampler import start_nodes
from xhgp.model.vehicle_messages import (
    BEHIND_FOCAL_M,
    last_frames,
    on_own_lanes,
    reachable_lanes,
    vehicles_aside,
    vehicles_behind_focal,
)
from xhgp.model.xhgp import XHGP

SILENT = ModelConfig(samples_train=40, samples_eval=60, silence_vehicles_behind=True)


def _road(*agents):
    return sb.scene(sb.straight_road().lanes, agents)


def _behind(scene) -> list[bool]:
    g = build_heterograph(scene)
    graph = torch.zeros(g[VEHICLE].num_nodes, dtype=torch.long)
    frame, observed = last_frames(g[VEHICLE].x, g[VEHICLE].mask)
    return vehicles_behind_focal(frame[:, :2], observed, graph, torch.tensor([FOCAL_INDEX])).tolist()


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
    frame, observed = last_frames(batch[VEHICLE].x, batch[VEHICLE].mask)
    behind = vehicles_behind_focal(frame[:, :2], observed, batch[VEHICLE].batch, focal)
    assert behind.tolist() == [False, True, False, False]  # in the second graph the car is 15 m ahead


def test_a_vehicle_never_observed_is_not_behind():
    scene = _road(sb.agent("lost", 0.0, -15.0))
    g = build_heterograph(scene)
    g[VEHICLE].mask[1] = False
    graph = torch.zeros(2, dtype=torch.long)
    frame, observed = last_frames(g[VEHICLE].x, g[VEHICLE].mask)
    assert not vehicles_behind_focal(frame[:, :2], observed, graph, torch.tensor([0]))[1]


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


@pytest.mark.parametrize("own_lanes", [False, True])
def test_a_prediction_with_the_rules_does_not_depend_on_its_batch(own_lanes):
    scenes = [
        _road(sb.agent("stopped", 0.0, -15.0)),
        _road(sb.agent("ahead", 0.0, 25.0, speed=4), sb.agent("behind", 3.5, -12.0, speed=7)),
        sb.t_junction(),
    ]
    torch.manual_seed(0)
    assert_alone_as_in_a_batch(XHGP(replace(SILENT, vehicles_join_own_lanes=own_lanes)).eval(), scenes)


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


def _two_lanes(*agents):
    """The straight road's three nodes (x = 0) and a parallel lane one lane to the left (x = -3.5, node 3)."""
    lanes = [*sb.straight_road().lanes, sb.lane(3, (-3.5, -10), (-3.5, 9))]
    return sb.scene(lanes, agents)


def _own_lane_edges(scene) -> set[tuple[int, int]]:
    g = build_heterograph(scene)
    position = last_frames(g[VEHICLE].x, g[VEHICLE].mask)[0][:, :2]
    poses = g[LANE].x.view(-1, *LANE_SHAPE)[..., :2]
    kept = on_own_lanes(g[V2L].edge_index, position, poses, g[LANE].mask, torch.tensor([FOCAL_INDEX]))
    return {tuple(e) for e in g[V2L].edge_index[:, kept].T.tolist()}


def test_a_vehicle_joins_only_the_lane_it_is_on_and_the_focal_car_every_lane():
    scene = _two_lanes(sb.agent("left lane", -3.5, 5.0), sb.agent("off centre", 1.5, 15.0))
    all_edges = {tuple(e) for e in build_heterograph(scene)[V2L].edge_index.T.tolist()}
    assert (1, 0) in all_edges and (1, 1) in all_edges  # the graph's 10 m radius joins it to the road too
    kept = _own_lane_edges(scene)
    assert {e for e in kept if e[0] == FOCAL_INDEX} == {(0, n) for n in range(4)}
    assert {e for e in kept if e[0] == 1} == {(1, 3)}
    assert {e for e in kept if e[0] == 2} == {(2, 1)}  # 1.5 m off the centreline is still on it


def test_a_car_in_the_adjacent_lane_sends_no_message_to_the_focal_lane():
    scene = _two_lanes(sb.agent("left lane", -3.5, 5.0))
    g = build_heterograph(scene)
    batch = next(iter(DataLoader([g], batch_size=1)))
    torch.manual_seed(0)
    out = XHGP(replace(SILENT, vehicles_join_own_lanes=True)).eval()(batch, torch.Generator().manual_seed(0))
    edges = g[V2L].edge_index.T.tolist()
    for layer in out.attention:
        alpha = layer["object"][V2L]
        for e, a in zip(edges, alpha, strict=True):
            heard = e[0] == FOCAL_INDEX or e == [1, 3]
            assert bool(torch.all(a > 0)) if heard else bool(torch.all(a == 0)), e


@pytest.mark.parametrize("method", ["attention", "gnnexplainer", "ig"])
def test_every_explanation_gives_the_messages_the_model_does_not_pass_importance_nought(method):
    from xhgp.explain import FrozenSample, explain_frozen

    scene = _two_lanes(sb.agent("behind", 0.0, -15.0), sb.agent("left lane", -3.5, 5.0, speed=3))
    torch.manual_seed(0)
    model = XHGP(replace(SILENT, vehicles_join_own_lanes=True)).eval()
    frozen = FrozenSample.of(model, scene, build_heterograph(scene), seed=0)
    e = explain_frozen(frozen, method, "best", seed=0)
    v2l, v2v = e.edges["v2l"], e.edges["v2v"]
    unheard = [
        v
        for s, d, v in zip(v2l.sources, v2l.destinations, v2l.values, strict=True)
        if s == "behind" or (s == "left lane" and d != "lane3:0")
    ]
    assert len(unheard) >= 3 and all(v == 0 for v in unheard)
    assert all(v == 0 for s, v in zip(v2v.sources, v2v.values, strict=True) if s == "behind")
    assert any(v > 0 for s, v in zip(v2v.sources, v2v.values, strict=True) if s == "left lane")


def _two_lanes_from_the_start(*agents):
    """`_two_lanes` with a lane change between node 0 and the left lane (node 3) both ways, and the focal
    car's start nodes found as extraction finds them (node 0)."""
    road = sb.straight_road().lanes
    lanes = [replace(road[0], proximal=(3,)), *road[1:], sb.lane(3, (-3.5, -10), (-3.5, 9), proximal=(0,))]
    scene = sb.scene(lanes, agents)
    return replace(scene, traversal=Traversal(initial_nodes(scene.lanes), (), ()))


def _aside(scene) -> list[bool]:
    g = build_heterograph(scene)
    frame, observed = last_frames(g[VEHICLE].x, g[VEHICLE].mask)
    poses = g[LANE].x.view(-1, *LANE_SHAPE)[..., :2]
    focal = torch.tensor([FOCAL_INDEX])
    own = on_own_lanes(g[V2L].edge_index, frame[:, :2], poses, g[LANE].mask, focal)
    lanes = torch.zeros(g[LANE].num_nodes, dtype=torch.long)
    reach = reachable_lanes(start_nodes(g[LANE].init, lanes, 1), g[SUCC].edge_index, hops=14)
    return vehicles_aside(g[V2L].edge_index, own, reach, frame[:, 2], observed, focal).tolist()


def test_the_lanes_a_traversal_can_reach_follow_successors_from_its_start_for_so_many_hops():
    g = build_heterograph(sb.t_junction())
    succ = g[SUCC].edge_index
    start = torch.tensor([True, False, False, False, False])
    assert reachable_lanes(start, succ, hops=14).tolist() == [True] * 5
    assert reachable_lanes(start, succ, hops=1).tolist() == [True, True, False, True, False]
    assert reachable_lanes(torch.tensor([False, False, True, False, False]), succ, hops=14).tolist() == [
        False,
        False,
        True,
        False,
        False,
    ]


def test_only_standing_vehicles_on_no_lane_the_focal_car_can_reach_are_aside():
    scene = _two_lanes_from_the_start(
        sb.agent("stopped left lane", -3.5, 5.0),
        sb.agent("moving left lane", -3.5, -5.0, speed=6),
        sb.agent("stopped ahead", 0.0, 25.0),
        sb.agent("parked off the road", 8.0, 12.0),
        sb.agent("creeping left lane", -3.5, 8.0, speed=0.6),
    )
    assert build_heterograph(scene)[PROX].edge_index.shape[1] == 2  # the left lane is a lane change away
    assert _aside(scene) == [False, True, False, False, True, False]  # vehicle 0 is the focal car
    standing_focal = replace(scene, focal=sb.focal(speed=0.0))
    assert not _aside(standing_focal)[0]


def _model_with(**rules) -> XHGP:
    torch.manual_seed(0)
    return XHGP(replace(SILENT, silence_vehicles_behind=False, **rules)).eval()


def test_a_vehicle_aside_predicts_as_if_its_vehicle_to_vehicle_edges_were_not_in_the_graph():
    from xhgp.graph import keep_edges

    scene = _two_lanes_from_the_start(
        sb.agent("stopped left lane", -3.5, 12.0), sb.agent("leader", 0.0, 14.0, speed=4)
    )
    ruled = _model_with(vehicles_join_own_lanes=True, silence_standing_vehicles_aside=True)
    plain = _model_with(vehicles_join_own_lanes=True)
    plain.load_state_dict(ruled.state_dict())
    g = build_heterograph(scene)
    from_aside = g[V2V].edge_index[0] == 1
    assert from_aside.any()
    cut = build_heterograph(scene)
    keep_edges(cut[V2V], ~from_aside)
    with_rule = predict_samples(ruled, [scene], seed=4)[0]
    edges_cut = predict_samples(plain, [InferenceInput(scene, graph=cut)], seed=4)[0]
    heard = predict_samples(plain, [scene], seed=4)[0]
    np.testing.assert_array_equal(with_rule.modes, edges_cut.modes)
    np.testing.assert_array_equal(with_rule.probabilities, edges_cut.probabilities)
    assert not np.array_equal(with_rule.modes, heard.modes)


def test_a_standing_vehicle_on_the_focal_lane_still_sends_its_messages():
    scene = _two_lanes_from_the_start(sb.agent("stopped ahead", 0.0, 12.0))
    batch = next(iter(DataLoader([build_heterograph(scene)], batch_size=1)))
    model = _model_with(silence_standing_vehicles_aside=True)
    out = model(batch, torch.Generator().manual_seed(0))
    from_it = batch[V2V].edge_index[0] == 1
    assert from_it.any()
    for layer in out.attention:
        assert torch.all(layer["object"][V2V][from_it].sum(-1) > 0)


def test_a_prediction_with_vehicles_aside_silenced_does_not_depend_on_its_batch():
    scenes = [
        _two_lanes_from_the_start(sb.agent("stopped left lane", -3.5, 5.0)),
        _two_lanes_from_the_start(sb.agent("ahead", 0.0, 12.0), sb.agent("parked", 8.0, 6.0)),
        replace(sb.t_junction(), traversal=Traversal((0,), (), ())),
    ]
    assert_alone_as_in_a_batch(_model_with(silence_standing_vehicles_aside=True), scenes)
