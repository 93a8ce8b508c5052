"""The heterograph of hand-built Scenes: exactly the paper's edges, and batching of any mixture of graphs."""

from __future__ import annotations

import torch
from torch_geometric.loader import DataLoader

from tests import scene_builders as sb
from xhgp.graph import build_heterograph
from xhgp.graph_schema import AGENT_SHAPE, EDGE_TYPES, LANE_SHAPE, NODE_TYPES, P2V, PROX, SUCC, V2L, V2V


def _pairs(graph, edge_type) -> set[tuple[int, int]]:
    return {tuple(e) for e in graph[edge_type].edge_index.t().tolist()}


def test_straight_road_is_a_chain_of_successors():
    g = build_heterograph(sb.straight_road())
    assert _pairs(g, SUCC) == {(0, 1), (1, 2)}
    assert _pairs(g, PROX) == set()
    assert _pairs(g, V2L) == {(0, 0), (0, 1), (0, 2)}  # the focal agent reaches every lane
    assert g["lane"].x.shape == (3, LANE_SHAPE[0] * LANE_SHAPE[1])
    assert g["vehicle"].x.shape == (1, AGENT_SHAPE[0] * AGENT_SHAPE[1])
    g.validate()


def test_t_junction_branches_and_other_vehicles_reach_lanes_within_10_m():
    s = sb.t_junction()
    s = sb.scene(s.lanes, [sb.agent("east", 17.5, 29.0), sb.agent("far", 40.0, -30.0)])
    g = build_heterograph(s)
    assert _pairs(g, SUCC) == {(0, 1), (0, 3), (1, 2), (3, 4)}
    v2l = _pairs(g, V2L)
    assert {(0, j) for j in range(5)} <= v2l
    # "east" at (17.5, 29): 1 m from road 2, 9.55 m from the right-turn connector's end (8, 28),
    # 20.2 m from the approach's end (0, 19)
    assert {j for i, j in v2l if i == 1} == {1, 2}
    assert not {j for i, j in v2l if i == 2}  # "far" is more than 10 m from every lane


def test_interaction_edges_at_19_9_and_20_1_m():
    s = sb.scene(
        [],
        [
            sb.agent("near", 19.9, 0.0),
            sb.agent("far", 20.1, 0.0),
            sb.agent("walker", 0.0, 19.9, "human.pedestrian.adult"),
            sb.agent("stroller", 0.0, -20.1, "human.pedestrian.adult"),
        ],
    )
    g = build_heterograph(s)
    # vehicles: 0 focal, 1 near (19.9 m), 2 far (20.1 m; 0.2 m from near)
    assert _pairs(g, V2V) == {(0, 1), (1, 0), (1, 2), (2, 1)}
    # pedestrians: 0 walker (19.9 m from the focal, 28.1 m from near), 1 stroller (20.1 m)
    assert _pairs(g, P2V) == {(0, 0)}


def test_removed_agent_leaves_no_node_and_no_edge():
    full = sb.scene([], [sb.agent("a", 5.0, 0.0), sb.agent("b", 10.0, 0.0)])
    without_a = sb.scene([], [sb.agent("b", 10.0, 0.0)])
    g_full, g = build_heterograph(full), build_heterograph(without_a)
    assert g_full["vehicle"].num_nodes == 3 and g["vehicle"].num_nodes == 2
    assert _pairs(g, V2V) == {(0, 1), (1, 0)}


def test_behaviour_cloning_labels():
    s = sb.straight_road()
    s = sb.scene(s.lanes, traversal=sb.Traversal((0,), (0, 1, 2), ((0, 1), (1, 2))))
    g = build_heterograph(s)
    assert g["lane"].init.tolist() == [True, False, False]
    assert g["lane"].goal.tolist() == [False, False, True]
    assert g[SUCC].visited.tolist() == [True, True]
    assert g.y.shape == (1, 12, 2)


def test_features_are_2d_and_masked():
    s = sb.scene([sb.lane(0, (0, 0), (0, 5))], [sb.agent("p", 3.0, 3.0, "human.pedestrian.adult")])
    g = build_heterograph(s)
    for nt in NODE_TYPES:
        assert g[nt].x.dim() == 2
    assert g["lane"].mask[0].tolist() == [True] * 6 + [False] * 14
    lane_x = g["lane"].x.view(1, *LANE_SHAPE)
    assert torch.all(lane_x[0, 6:] == 0)


def test_batching_graphs_without_pedestrians_or_edges():
    graphs = [
        build_heterograph(sb.scene()),  # the focal agent alone: no lanes, no edges at all
        build_heterograph(sb.straight_road()),
        build_heterograph(sb.scene([], [sb.agent("p", 1.0, 1.0, "human.pedestrian.adult")])),
    ]
    batch = next(iter(DataLoader(graphs, batch_size=3)))
    assert batch.num_graphs == 3
    assert batch["vehicle"].num_nodes == 3 and batch["pedestrian"].num_nodes == 1
    assert batch["lane"].num_nodes == 3
    for et in EDGE_TYPES:
        assert batch[et].edge_index.shape[0] == 2
    assert _pairs(batch, SUCC) == {(0, 1), (1, 2)}
    assert _pairs(batch, P2V) == {(0, 2)}  # offset to the third graph's focal vehicle
    assert batch["vehicle"].ptr.tolist() == [0, 1, 2, 3]
