"""Filling bridged gaps with lane nodes (`model.fill_lane_gaps`), on hand-built roads."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from tests import scene_builders as sb
from tests.model.batch_checks import assert_alone_as_in_a_batch
from tests.model.test_lane_gaps import GAP_M, _edges, _labelled, _road_missing_its_middle
from xhgp.errors import UserError
from xhgp.graph import build_heterograph, node_ids
from xhgp.graph_schema import LANE, SUCC, V2L
from xhgp.inference import predict_samples
from xhgp.model.config import ModelConfig
from xhgp.model.lane_gap_fill import fill_lane_gaps, filled_scene, is_fill_key
from xhgp.model.xhgp import XHGP
from xhgp.training.config import TrainConfig
from xhgp.training.train import _refuse_what_the_model_lacks

FILL = "gap:lane0:0>lane2:0"
RULES_MODEL = XHGP(
    ModelConfig(bridge_lane_gaps_m=GAP_M, bridge_lost_turns=True, fill_lane_gaps=True, fill_lost_start=True)
)  # only its `prepared` is called: the lane rules, no weights


def _filling_model(**extra) -> XHGP:
    config = ModelConfig(
        samples_train=40, samples_eval=60, bridge_lane_gaps_m=GAP_M, fill_lane_gaps=True, **extra
    )
    return XHGP(config).eval()


def test_the_lost_node_is_filled_back_along_the_lane():
    cut = _labelled(_road_missing_its_middle())
    filled = filled_scene(cut, build_heterograph(cut), GAP_M)
    assert [n.key for n in filled.lanes] == ["lane0:0", "lane2:0", f"{FILL}:0"]
    fill = filled.lanes[2]
    np.testing.assert_allclose(fill.poses[:, 0], 0.0, atol=1e-9)  # on the lane's line, heading along it
    np.testing.assert_allclose(fill.poses[:, 1], np.arange(10.0, 30.0), atol=1e-6)  # y 9 .. 30, 1 m apart
    np.testing.assert_allclose(fill.poses[:, 2], 0.0, atol=1e-6)
    assert not fill.flags.any()  # no stop line, crossing or light is known where the node was lost
    assert filled.lanes[0].successors == (fill.node_id,) and fill.successors == (filled.lanes[1].node_id,)
    assert is_fill_key(fill.key) and not is_fill_key("lane0:0")
    assert len(cut.lanes) == 2 and cut.lanes[0].successors == ()  # the input Scene as it was


def test_a_long_gap_is_filled_with_chained_nodes_of_at_most_20_poses():
    lanes = [sb.lane(0, (0, -10), (0, 9)), sb.lane(2, (0, 50), (0, 69))]  # 41 m: two nodes lost
    cut = _labelled(lanes)
    filled = filled_scene(cut, build_heterograph(cut), GAP_M)
    fills = filled.lanes[2:]
    assert [len(n.poses) for n in fills] == [20, 20]
    assert [n.key for n in fills] == [f"{FILL}:0", f"{FILL}:1"]
    assert fills[0].successors == (fills[1].node_id,) and fills[1].successors == (filled.lanes[1].node_id,)
    along = np.concatenate([filled.lanes[i].poses[:, :2] for i in (0, 2, 3, 1)])  # the road, in order
    assert np.hypot(*np.diff(along, axis=0).T).max() < 1.1  # poses about 1 m apart, across the seams too


def test_a_turn_is_filled_along_a_bend():
    # the approach ends at y 9; its connector, a right turn onto the eastbound exit starting at (8, 17), lost
    lanes = [sb.lane(0, (0, -10), (0, 9)), sb.lane(2, (8, 17), (27, 17))]
    cut = _labelled(lanes)
    filled = filled_scene(cut, build_heterograph(cut), GAP_M, turns=True)
    fill = filled.lanes[2]
    yaw = fill.poses[:, 2]
    assert np.all(np.diff(yaw) < 0) and -np.pi / 2 < yaw.min() and yaw.max() < 0  # turning right, smoothly
    assert np.hypot(*(fill.poses[0, :2] - (0, 9))) < 1.5 and np.hypot(*(fill.poses[-1, :2] - (8, 17))) < 1.5
    assert filled_scene(cut, build_heterograph(cut), GAP_M) is cut  # without turns: no straight bridge


def test_a_complete_road_is_left_as_it_is():
    road = _labelled(sb.straight_road().lanes)
    graph = build_heterograph(road)
    assert fill_lane_gaps(road, graph, GAP_M) == (road, graph)


def test_a_car_standing_in_the_gap_starts_on_the_filled_node():
    lanes = [sb.lane(0, (0, -30), (0, -11)), sb.lane(2, (0, 10), (0, 29))]  # the car's own node lost
    cut = _labelled(lanes)
    prediction = predict_samples(_filling_model(), [cut], seed=1)[0]
    assert prediction.start_nodes == (f"{FILL}:0",)
    assert all(route[0] == f"{FILL}:0" for route, _ in prediction.traversals)


def test_an_edited_graph_gets_the_filled_nodes_as_the_filled_scene_builds_them():
    cut = _labelled(_road_missing_its_middle(), [sb.agent("near", 3, 20), sb.agent("far", 30, 60)])
    graph = build_heterograph(cut)
    graph[SUCC].message_mask = torch.zeros(0, dtype=torch.bool)  # as a graph-level edit would carry
    scene, extended = fill_lane_gaps(cut, graph, GAP_M)
    built = build_heterograph(scene)
    for key in ("x", "mask", "init", "goal"):
        assert torch.equal(extended[LANE][key], built[LANE][key])
    assert _edges(extended) == _edges(built)
    v2l = {et: set(map(tuple, g[V2L].edge_index.T.tolist())) for et, g in (("e", extended), ("b", built))}
    assert v2l["e"] == v2l["b"] and (1, 2) in v2l["e"]  # the agent 3 m beside the gap joins the filled node
    assert extended[SUCC].message_mask.tolist() == [True, True]  # an appended edge passes messages
    assert len(node_ids(scene)[LANE]) == extended[LANE].num_nodes


def test_the_model_drives_through_the_filled_gap_and_names_the_node():
    cut = _labelled(_road_missing_its_middle())
    torch.manual_seed(0)
    model = _filling_model()
    prediction = predict_samples(model, [cut], seed=1)[0]
    routes = {route for route, _ in prediction.traversals}
    assert any(r[:3] == ("lane0:0", f"{FILL}:0", "lane2:0") for r in routes)
    assert (f"{FILL}:0", "lane2:0") in prediction.edge_probabilities
    scene, graph = model.prepared(cut)
    assert model.prepared(scene, graph)[0] is scene  # a prepared sample is its own preparation


@pytest.mark.kernel_sensitive  # .ci/run runs it again on the AVX2 kernel path
def test_a_filled_prediction_does_not_depend_on_its_batch():
    torch.manual_seed(0)
    scenes = [
        _labelled(_road_missing_its_middle()),
        _labelled(sb.straight_road().lanes),
        _labelled([sb.lane(0, (0, -30), (0, -11)), sb.lane(2, (0, 10), (0, 29))]),
    ]
    assert_alone_as_in_a_batch(_filling_model(bridge_lost_turns=True), scenes)


@pytest.mark.parametrize("method", ["attention", "gnnexplainer", "ig"])
def test_an_explanation_explains_the_filled_sample(method):
    from xhgp.explain.registry import explain

    torch.manual_seed(0)
    explanation = explain(
        _filling_model(), _labelled(_road_missing_its_middle()), method=method, target="route"
    )
    succ = explanation.edges["succ"]
    pairs = set(zip(succ.sources, succ.destinations, strict=True))
    assert pairs == {("lane0:0", f"{FILL}:0"), (f"{FILL}:0", "lane2:0")}
    assert np.isfinite(succ.values).all()


def _exit_to_the_right():
    """The eastbound exit a right turn from the car's pose (the origin, heading north) reaches: 8 m ahead,
    8 m to the right."""
    return sb.lane(2, (8, 8), (27, 8))


def test_a_car_whose_turning_connector_was_lost_starts_on_a_node_from_where_it_stands():
    cut = _labelled([_exit_to_the_right()])
    filled = filled_scene(cut, build_heterograph(cut), GAP_M, lost_start=True)
    start = filled.lanes[-1]
    assert start.key == "gap:start>lane2:0:0" and start.successors == (filled.lanes[0].node_id,)
    np.testing.assert_allclose(start.poses[0], 0.0, atol=1e-12)  # the car stands on its first pose
    assert filled.traversal.initial_nodes == (start.node_id,)
    assert filled_scene(cut, build_heterograph(cut), GAP_M) is cut  # not without lost_start
    prediction = predict_samples(_filling_model(fill_lost_start=True), [cut], seed=1)[0]
    assert prediction.start_nodes == ("gap:start>lane2:0:0",)


def test_a_car_heading_across_the_node_it_stands_on_may_also_start_on_the_turn():
    across = sb.lane(1, (5, -8.66), (-5, 8.66))  # under the car, heading 30 degrees off its own
    cut = _labelled([across, _exit_to_the_right()])
    filled = filled_scene(cut, build_heterograph(cut), GAP_M, lost_start=True)
    keys = [
        filled.lanes[[n.node_id for n in filled.lanes].index(i)].key for i in filled.traversal.initial_nodes
    ]
    assert sorted(keys) == ["gap:start>lane2:0:0", "lane1:0"]  # the policy chooses; both are there


def test_a_car_on_its_own_lane_gets_no_start_node():
    road = _labelled([*sb.straight_road().lanes, _exit_to_the_right()])
    assert filled_scene(road, build_heterograph(road), GAP_M, lost_start=True) is road


def test_filling_needs_the_bridges_and_is_refused_for_training():
    with pytest.raises(ValueError, match="fill_lane_gaps"):
        ModelConfig(fill_lane_gaps=True)
    with pytest.raises(ValueError, match="fill_lost_start"):
        ModelConfig(bridge_lane_gaps_m=GAP_M, fill_lost_start=True)
    with pytest.raises(ValueError, match="bridge_lost_turns"):
        ModelConfig(bridge_lost_turns=True)
    config = dataclasses.replace(
        TrainConfig(), model=ModelConfig(bridge_lane_gaps_m=GAP_M, fill_lane_gaps=True)
    )
    with pytest.raises(UserError, match="inference rule"):
        _refuse_what_the_model_lacks(config)


def test_the_explanations_are_scored_on_the_filled_sample():
    from xhgp.explain.evaluation import evaluate_explanations

    torch.manual_seed(0)
    cut = _labelled(_road_missing_its_middle())
    results = evaluate_explanations(
        _filling_model(), [cut], ("attention",), thresholds=(0.5,), progress=False
    )
    summary = results["attention"].at_threshold
    assert summary.samples == 1
    assert np.isfinite([summary.fid_plus_ade, summary.fid_minus_ade, summary.sparsity]).all()


def test_the_prediction_carries_the_filled_nodes_and_the_figure_draws_them():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from xhgp.viz.counterfactual_view import counterfactual_figure

    cut = _labelled(_road_missing_its_middle())
    prediction = predict_samples(_filling_model(), [cut], seed=1)[0]
    assert [n.key for n in prediction.filled_lanes] == [f"{FILL}:0"]
    plain = predict_samples(XHGP(ModelConfig(samples_train=40, samples_eval=60)).eval(), [cut], seed=1)[0]
    assert plain.filled_lanes == ()
    filled = [n.poses[:, :2] for n in prediction.filled_lanes]
    fig, axes = counterfactual_figure(
        cut, cut, plain.modes, plain.probabilities, prediction.modes, prediction.probabilities,
        filled_lanes=((), filled),
    )  # fmt: skip

    def drawn(ax) -> bool:
        paths = [p.vertices for c in ax.collections for p in c.get_paths()]
        return any(v.shape == filled[0].shape and np.allclose(v, filled[0]) for v in paths)

    assert drawn(axes[1]) and not drawn(axes[0])  # the counterfactual panel's model filled the gap
    plt.close(fig)


@settings(derandomize=True, max_examples=30, deadline=None)
@given(scene_index=st.integers(0, 100), recall=st.floats(0.5, 0.95), draw=st.integers(0, 2**16))
def test_any_lost_lanes_of_a_demo_sample_fill_the_same_built_or_extended(
    demo_scenes, scene_index, recall, draw
):
    from dsl.edits.lane_nodes import keep_lanes

    base = demo_scenes[scene_index % len(demo_scenes)]
    rng = np.random.default_rng(draw)
    cut = keep_lanes(base, {n.node_id for n in base.lanes if rng.random() < recall})
    built, built_graph = fill_lane_gaps(cut, None, GAP_M, turns=True, lost_start=True)
    extended, extended_graph = fill_lane_gaps(cut, build_heterograph(cut), GAP_M, turns=True, lost_start=True)
    assert [n.key for n in built.lanes] == [n.key for n in extended.lanes]
    for key in ("x", "mask", "init", "goal"):
        assert torch.equal(built_graph[LANE][key], extended_graph[LANE][key])
    assert _edges(built_graph) == _edges(extended_graph)
    keys = [n.key for n in built.lanes]
    assert len(set(keys)) == len(keys)  # stable ids stay unique
    originals = {n.node_id for n in cut.lanes}
    for before, after in zip(cut.lanes, built.lanes, strict=False):
        assert set(before.successors) <= set(after.successors)  # nothing of the map is taken away
    for node in built.lanes[len(cut.lanes) :]:
        assert is_fill_key(node.key) and 0 < len(node.poses) <= 20 and np.isfinite(node.poses).all()
        assert len(node.successors) == 1 and not node.flags.any()
    fills = {n.node_id: n.successors[0] for n in built.lanes[len(cut.lanes) :]}
    for node_id in fills:  # every filled chain leads on to a node of the map (a lost start maybe via a gap's)
        for _ in range(len(fills) + 1):
            node_id = fills.get(node_id, node_id)
        assert node_id in originals
    # a dead end may turn onto a filled node: the model's bridges join it (not filled again), and a prepared
    # sample is its own preparation
    scene, graph = RULES_MODEL.prepared(cut)
    again, again_graph = RULES_MODEL.prepared(scene, graph)
    assert [n.key for n in again.lanes] == keys
    assert _edges(again_graph) == _edges(graph) and torch.equal(again_graph[LANE].init, graph[LANE].init)
