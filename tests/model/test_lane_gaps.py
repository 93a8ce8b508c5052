"""Bridging the gaps lost lane nodes leave (`model.bridge_lane_gaps_m`), case by case on hand-built roads."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tests import scene_builders as sb
from tests.model.batch_checks import assert_alone_as_in_a_batch
from xhgp.data.nuscenes import DEFAULT_SETTINGS
from xhgp.data.traversal import ground_truth_traversal
from xhgp.graph import build_heterograph
from xhgp.graph_schema import LANE, SUCC
from xhgp.inference import predict_samples
from xhgp.model.config import ModelConfig
from xhgp.model.lane_gaps import bridge_lane_gaps
from xhgp.model.xhgp import XHGP

GAP_M = 45.0


def _labelled(lanes, agents=()):
    """A Scene of `lanes` with the focal car at the origin driving north at 5 m/s, its labels computed."""
    traversal = ground_truth_traversal(tuple(lanes), sb.focal().future, DEFAULT_SETTINGS.extent)
    return sb.scene(lanes, agents, None, traversal)


def _road_missing_its_middle(*others):
    """`straight_road` with node 1 (y 10-29) lost: 0 ends at y = 9 with no successor, 2 starts at y = 30."""
    return [sb.lane(0, (0, -10), (0, 9)), sb.lane(2, (0, 30), (0, 49)), *others]


def _edges(graph) -> set[tuple[int, int]]:
    return set(map(tuple, graph[SUCC].edge_index.T.tolist()))


def test_a_lane_cut_by_a_lost_node_is_joined_across_the_gap():
    graph = build_heterograph(_labelled(_road_missing_its_middle()))
    repaired = bridge_lane_gaps(graph, GAP_M)
    assert _edges(graph) == set()
    assert _edges(repaired) == {(0, 1)}  # node ids renumbered: lane2 is node 1
    assert repaired[SUCC].visited.tolist() == [False]  # a bridge is no recorded edge
    assert graph[SUCC].edge_index.shape == (2, 0)  # the input graph is left as it was
    assert bridge_lane_gaps(repaired, GAP_M) is repaired  # a repaired graph is its own repair


def test_a_complete_road_is_returned_as_it_is():
    graph = build_heterograph(_labelled(sb.straight_road().lanes))
    assert bridge_lane_gaps(graph, GAP_M) is graph


@pytest.mark.parametrize(
    "beyond",
    [
        pytest.param(sb.lane(2, (0, 49), (0, 30)), id="oncoming"),
        pytest.param(sb.lane(2, (0, 60), (0, 79)), id="farther than the gap allowed"),
        pytest.param(sb.lane(2, (6, 12), (6, 31)), id="a lane over"),
        pytest.param(sb.lane(2, (0, 0), (0, 19)), id="starting behind the end"),
        pytest.param(sb.lane(2, (0, 30), (19, 30)), id="turned across"),
    ],
)
def test_no_bridge_to_a_node_that_does_not_continue_the_lane(beyond):
    graph = build_heterograph(_labelled([sb.lane(0, (0, -10), (0, 9)), beyond]))
    assert bridge_lane_gaps(graph, GAP_M) is graph


def test_no_bridge_to_a_node_whose_predecessor_is_there():
    lanes = [
        sb.lane(0, (0, -10), (0, 9)),
        sb.lane(3, (5, 10), (1, 29), successors=(2,)),
        sb.lane(2, (0, 30), (0, 49)),
    ]
    graph = build_heterograph(_labelled(lanes))
    assert bridge_lane_gaps(graph, GAP_M) is graph


def test_the_nearest_node_straight_ahead_is_chosen():
    lanes = _road_missing_its_middle(sb.lane(3, (1.0, 22), (1.0, 41)))  # starts nearer but 1 m aside
    graph = build_heterograph(_labelled(lanes))
    ahead = {n: i for i, n in enumerate(("lane0", "lane2", "lane3"))}
    assert _edges(bridge_lane_gaps(graph, GAP_M)) == {(ahead["lane0"], ahead["lane2"])}


def test_a_car_whose_own_node_was_lost_starts_on_its_lane_not_the_oncoming_one():
    # the car at the origin; its node (y -10..9) lost; the oncoming lane 3 m to the left is the nearest pose
    lanes = [sb.lane(1, (0, 12), (0, 31)), sb.lane(4, (-3, 20), (-3, 1))]
    graph = build_heterograph(_labelled(lanes))
    assert graph[LANE].init.tolist() == [False, True]  # the labels' fallback: the nearest pose, any heading
    repaired = bridge_lane_gaps(graph, GAP_M)
    assert repaired[LANE].init.tolist() == [True, False]
    assert graph[LANE].init.tolist() == [False, True]


def test_a_car_on_its_lane_keeps_its_start():
    graph = build_heterograph(_labelled(_road_missing_its_middle()))
    assert torch.equal(bridge_lane_gaps(graph, GAP_M)[LANE].init, graph[LANE].init)


def test_the_model_drives_through_the_gap_and_a_complete_map_predicts_as_without_the_rule():
    torch.manual_seed(0)
    plain = XHGP(ModelConfig(samples_train=40, samples_eval=60)).eval()
    bridged = XHGP(ModelConfig(samples_train=40, samples_eval=60, bridge_lane_gaps_m=GAP_M)).eval()
    bridged.load_state_dict(plain.state_dict())
    cut = _labelled(_road_missing_its_middle())
    routes = {
        name: {route for route, _ in predict_samples(model, [cut], seed=1)[0].traversals}
        for name, model in (("plain", plain), ("bridged", bridged))
    }
    assert not any("lane2:0" in r for r in routes["plain"])  # the path must end at the gap
    assert any(r[:2] == ("lane0:0", "lane2:0") for r in routes["bridged"])
    complete = _labelled(sb.straight_road().lanes, [sb.agent("a", 3, 10, speed=4)])
    a, b = (predict_samples(m, [complete], seed=1)[0] for m in (plain, bridged))
    np.testing.assert_array_equal(a.modes, b.modes)
    np.testing.assert_array_equal(a.probabilities, b.probabilities)


def test_a_bridged_prediction_does_not_depend_on_its_batch():
    torch.manual_seed(0)
    model = XHGP(ModelConfig(samples_train=40, samples_eval=60, bridge_lane_gaps_m=GAP_M)).eval()
    scenes = [
        _labelled(_road_missing_its_middle()),
        _labelled(sb.straight_road().lanes),
        _labelled([sb.lane(1, (0, 12), (0, 31)), sb.lane(4, (-3, 20), (-3, 1))]),
    ]
    assert_alone_as_in_a_batch(model, scenes)


@pytest.mark.parametrize("gap", [-1.0, math.inf])
def test_an_impossible_gap_is_refused(gap):
    with pytest.raises(ValueError, match="bridge_lane_gaps_m"):
        ModelConfig(bridge_lane_gaps_m=gap)


def test_a_batch_is_bridged_graph_by_graph():
    from torch_geometric.data import Batch

    graphs = [
        build_heterograph(_labelled(_road_missing_its_middle())),
        build_heterograph(_labelled(sb.straight_road().lanes)),
        build_heterograph(_labelled([sb.lane(1, (0, 12), (0, 31)), sb.lane(4, (-3, 20), (-3, 1))])),
        build_heterograph(_labelled(_road_missing_its_middle(sb.lane(3, (1.0, 22), (1.0, 41))))),
    ]
    batched = bridge_lane_gaps(Batch.from_data_list(graphs), GAP_M)
    one_by_one = Batch.from_data_list([bridge_lane_gaps(g, GAP_M) for g in graphs])
    assert _edges(batched) == _edges(one_by_one)  # no bridge from one graph into another
    assert torch.equal(batched[LANE].init, one_by_one[LANE].init)


@pytest.mark.parametrize("method", ["attention", "gnnexplainer", "ig"])
def test_an_explanation_explains_the_bridged_graph_the_model_read(method):
    from xhgp.explain.registry import explain

    torch.manual_seed(0)
    model = XHGP(ModelConfig(samples_train=40, samples_eval=60, bridge_lane_gaps_m=GAP_M)).eval()
    explanation = explain(model, _labelled(_road_missing_its_middle()), method=method, target="route")
    succ = explanation.edges["succ"]
    assert list(zip(succ.sources, succ.destinations, strict=True)) == [("lane0:0", "lane2:0")]  # the bridge
    assert len(succ.values) == 1 and np.isfinite(succ.values).all()


def _junction_missing_its_right_turn(end_y: float = 9.0):
    """The northbound approach ends at `end_y` (its right-turn connector lost); the eastbound exit it led to
    starts 8 m ahead, 8 m to the right, and keeps its predecessor from the west."""
    return [
        sb.lane(0, (0, end_y - 19), (0, end_y)),
        sb.lane(2, (8, end_y + 8), (27, end_y + 8)),
        sb.lane(3, (-12, end_y + 8), (7, end_y + 8), successors=(2,)),
    ]


def test_a_dead_end_whose_connector_was_lost_turns_onto_the_exit_lane():
    graph = build_heterograph(_labelled(_junction_missing_its_right_turn()))
    assert (
        bridge_lane_gaps(graph, GAP_M) is graph
    )  # no straight bridge: the exit is turned and has a predecessor
    assert _edges(bridge_lane_gaps(graph, GAP_M, turns=True)) == _edges(graph) | {(0, 1)}


def test_no_turn_from_a_lane_that_ends_at_the_crops_edge():
    graph = build_heterograph(_labelled(_junction_missing_its_right_turn(end_y=77.0)))  # 3 m from y = 80
    assert bridge_lane_gaps(graph, GAP_M, turns=True) is graph


@pytest.mark.parametrize(
    "beyond",
    [
        pytest.param(sb.lane(2, (8, 17), (8, -2)), id="a U-turn"),
        pytest.param(sb.lane(2, (-8, 17), (11, 17)), id="to the left but heading right"),
        pytest.param(sb.lane(2, (30, 40), (49, 40)), id="farther than a turn reaches"),
    ],
)
def test_no_turn_onto_a_node_no_turn_reaches(beyond):
    graph = build_heterograph(_labelled([sb.lane(0, (0, -10), (0, 9)), beyond]))
    assert bridge_lane_gaps(graph, GAP_M, turns=True) is graph
