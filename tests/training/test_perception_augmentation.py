"""Perception augmentation of training batches: lanes and agents dropped, histories made noisy, the focal
agent untouched, and the behaviour-cloning target following the lanes that are left."""

from __future__ import annotations

import pytest
import torch
from torch_geometric.data import Batch

from xhgp.graph import build_heterograph, ensure_agent_futures
from xhgp.graph_schema import AGENT_SHAPE, LANE, NODE_TYPES, PEDESTRIAN, PROX, SUCC, VEHICLE
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP, training_loss
from xhgp.training.augment import PerceptionAugmentation, augment_perception, recorded_paths


@pytest.fixture(scope="module")
def batch(demo_scenes):
    graphs = [build_heterograph(s) for s in demo_scenes[:16]]
    return Batch.from_data_list(graphs)


def _lane_key(x: torch.Tensor) -> tuple:
    return tuple(torch.round(x * 1000).long().tolist())  # a lane node's poses and flags identify it


def _paths_by_pose(b) -> list[list[tuple]]:
    return [[_lane_key(b[LANE].x[node]) for node, _, _ in path] for path in recorded_paths(b)]


def test_nothing_asked_changes_nothing(batch):
    out = augment_perception(batch, PerceptionAugmentation(), torch.Generator().manual_seed(0))
    for nt in NODE_TYPES:
        assert torch.equal(out[nt].x, batch[nt].x)
    assert torch.equal(out[LANE].goal, batch[LANE].goal) and torch.equal(
        out[SUCC].visited, batch[SUCC].visited
    )


def test_the_same_generator_gives_the_same_augmented_batch(batch):
    aug = PerceptionAugmentation(
        lane_dropout=0.7, path_node_dropout=0.5, agent_dropout=0.5, history_noise=0.5
    )
    one = augment_perception(batch, aug, torch.Generator().manual_seed(3))
    two = augment_perception(batch, aug, torch.Generator().manual_seed(3))
    for nt in NODE_TYPES:
        assert torch.equal(one[nt].x, two[nt].x)
    assert torch.equal(one[LANE].goal, two[LANE].goal)


def test_lane_dropout_keeps_each_path_up_to_its_first_gap(batch):
    aug = PerceptionAugmentation(lane_dropout=1.0, lane_recall_min=0.5, path_node_dropout=1.0)
    out = augment_perception(batch, aug, torch.Generator().manual_seed(1))
    assert out[LANE].num_nodes < batch[LANE].num_nodes
    before, after = _paths_by_pose(batch), _paths_by_pose(out)
    cut_somewhere = 0
    for g, (full, left) in enumerate(zip(before, after, strict=True)):
        assert left == full[: len(left)], g  # a prefix of the recorded path, in order
        kept = {_lane_key(x) for x in out[LANE].x[out[LANE].batch == g]}
        gap = next((i for i, key in enumerate(full) if key not in kept), None)
        assert len(left) == (len(full) if gap is None else gap), g  # ... as far as the lanes carry it
        goals = torch.nonzero(out[LANE].goal & (out[LANE].batch == g))[:, 0]
        assert [_lane_key(out[LANE].x[n]) for n in goals] == ([left[-1]] if left else [])
        cut_somewhere += gap is not None
    assert cut_somewhere >= len(before) // 2  # path_node_dropout cut every path longer than one node


def test_agent_dropout_and_history_noise_never_touch_the_focal_agent(batch):
    aug = PerceptionAugmentation(
        agent_dropout=1.0, agent_recall_min=0.0, history_noise=1.0, history_noise_std_m=0.5
    )
    out = augment_perception(batch, aug, torch.Generator().manual_seed(2))
    graphs = int(batch.num_graphs)
    focal_before = batch[VEHICLE].x[batch[VEHICLE].ptr[:-1]]
    focal_after = out[VEHICLE].x[out[VEHICLE].ptr[:-1]]
    assert torch.equal(focal_after, focal_before)  # vehicle 0 of each graph, its history as it was
    assert out[VEHICLE].num_nodes < batch[VEHICLE].num_nodes and out[VEHICLE].num_nodes >= graphs
    assert torch.equal(
        out[VEHICLE].ptr,
        torch.cat(
            [torch.zeros(1, dtype=torch.long), torch.bincount(out[VEHICLE].batch, minlength=graphs).cumsum(0)]
        ),
    )
    kept = out[PEDESTRIAN]
    if kept.num_nodes:  # noise only on the frames a pedestrian was seen
        seq = kept.x.view(-1, *AGENT_SHAPE)
        assert torch.all(seq[~kept.mask.bool()][:, :2] == 0)


def test_agent_dropout_can_spare_the_counterfactual_graphs(demo_scenes):
    graphs = [ensure_agent_futures(build_heterograph(s)) for s in demo_scenes[:6]]
    for g, graph in enumerate(graphs):
        graph.counterfactual = torch.tensor([g % 2 == 1])
    marked = Batch.from_data_list(graphs)
    aug = PerceptionAugmentation(
        agent_dropout=1.0, agent_recall_min=0.0, agent_dropout_on_counterfactuals=False
    )
    out = augment_perception(marked, aug, torch.Generator().manual_seed(5))
    assert torch.equal(out.counterfactual, marked.counterfactual)
    for nt in (VEHICLE, PEDESTRIAN):
        before = torch.bincount(marked[nt].batch, minlength=6)
        after = torch.bincount(out[nt].batch, minlength=6)
        cf = marked.counterfactual.bool()
        assert torch.equal(after[cf], before[cf])  # every agent of a counterfactual graph kept
    before = torch.bincount(marked[VEHICLE].batch, minlength=6)
    after = torch.bincount(out[VEHICLE].batch, minlength=6)
    factual = ~marked.counterfactual.bool()
    assert torch.all(after[factual] <= before[factual]) and after[factual].sum() < before[factual].sum()
    everywhere = augment_perception(
        marked, PerceptionAugmentation(agent_dropout=1.0), torch.Generator().manual_seed(5)
    )
    cf = marked.counterfactual.bool()
    assert torch.bincount(everywhere[VEHICLE].batch, minlength=6)[cf].sum() < before[cf].sum()


def test_the_model_trains_on_an_augmented_batch(batch):
    aug = PerceptionAugmentation(
        lane_dropout=1.0, lane_recall_min=0.3, path_node_dropout=0.5, agent_dropout=0.5, history_noise=0.5
    )
    out = augment_perception(batch, aug, torch.Generator().manual_seed(4))
    model = XHGP(ModelConfig(hidden=16, path_attention=16, path_heads=2, samples_train=12, modes=4))
    model.train()
    loss, parts = training_loss(model(out, torch.Generator().manual_seed(0)), out)
    loss.backward()
    assert torch.isfinite(loss) and parts["bc"] >= 0
    assert all(p.grad is None or torch.isfinite(p.grad).all() for p in model.parameters())


def test_bad_probabilities_are_refused():
    with pytest.raises(ValueError, match="lane_dropout must be between 0 and 1"):
        PerceptionAugmentation(lane_dropout=1.5)
    with pytest.raises(ValueError, match="history_noise_std_m must be >= 0"):
        PerceptionAugmentation(history_noise_std_m=-1)
    with pytest.raises(ValueError, match="agent_frame_recall_min must be between 0 and 1"):
        PerceptionAugmentation(agent_frame_recall_min=-0.1)


def _with_masks_like(scene, graph):
    """The Scene as the DSL's agent_recall leaves it when it keeps exactly the frames each agent node of
    `graph` still has (nodes in the Scene's graph order): missed frames zeroed and unmasked."""
    from dataclasses import replace

    import numpy as np

    from xhgp.graph import graph_agents

    masks = {
        a.instance_token: mask
        for nt, agents in graph_agents(scene).items()
        for a, mask in zip(agents, graph[nt].mask.bool().numpy(), strict=True)
    }

    def masked(a):
        mask = masks[a.instance_token]
        return replace(
            a,
            history=np.where(mask[:, None], a.history, 0.0),
            history_mask=mask,
            heading=np.where(mask, a.heading, 0.0),
        )

    return replace(scene, agents=tuple(masked(a) for a in scene.agents))


def test_agent_frame_dropout_masks_frames_as_the_dsl_agent_recall_does(demo_scenes):
    scene = max(demo_scenes, key=lambda s: len(s.agents))
    graph = ensure_agent_futures(build_heterograph(scene))
    graph.counterfactual = torch.tensor([True])  # spared: every agent keeps a frame, so rows stay aligned
    aug = PerceptionAugmentation(
        agent_frame_dropout=1.0, agent_frame_recall_min=0.3, agent_dropout_on_counterfactuals=False
    )
    out = augment_perception(Batch.from_data_list([graph]), aug, torch.Generator().manual_seed(7))
    seen = graph[VEHICLE].mask.bool()
    assert torch.equal(out[VEHICLE].x[0], graph[VEHICLE].x[0])  # the focal agent as it was
    assert torch.equal(out[VEHICLE].mask[0], graph[VEHICLE].mask[0])
    assert 0 < out[VEHICLE].mask[1:].sum() < seen[1:].sum()  # some frames of the others missed, not all
    assert torch.all(out[VEHICLE].mask.bool() <= seen)  # a frame never seen is never made up
    rebuilt = build_heterograph(_with_masks_like(scene, out))
    for nt in (VEHICLE, PEDESTRIAN):
        assert out[nt].num_nodes == graph[nt].num_nodes and out[nt].mask.any(dim=1).all()
        assert torch.equal(out[nt].mask.bool(), rebuilt[nt].mask.bool()), nt
        assert torch.equal(out[nt].x, rebuilt[nt].x), nt  # what the model sees at test time, frame for frame


def test_agent_frame_dropout_removes_agents_left_without_frames(batch):
    aug = PerceptionAugmentation(agent_frame_dropout=1.0, agent_frame_recall_min=0.0)
    out = augment_perception(batch, aug, torch.Generator().manual_seed(8))
    graphs = int(batch.num_graphs)
    assert torch.equal(out[VEHICLE].x[out[VEHICLE].ptr[:-1]], batch[VEHICLE].x[batch[VEHICLE].ptr[:-1]])
    assert graphs <= out[VEHICLE].num_nodes < batch[VEHICLE].num_nodes  # some agents lost every frame
    for nt in (VEHICLE, PEDESTRIAN):
        assert out[nt].mask.bool().any(dim=1).all()  # no node without an observed frame
        seq = out[nt].x.view(-1, *AGENT_SHAPE)
        assert torch.all(seq[~out[nt].mask.bool()] == 0)  # a missed frame carries nothing
    untouched = augment_perception(
        batch, PerceptionAugmentation(agent_frame_dropout=0.0), torch.Generator().manual_seed(8)
    )
    assert untouched[VEHICLE].num_nodes == batch[VEHICLE].num_nodes


def test_visited_edges_exist_only_between_kept_nodes(batch):
    out = augment_perception(
        batch, PerceptionAugmentation(lane_dropout=1.0, lane_recall_min=0.0), torch.Generator().manual_seed(5)
    )
    for et in (SUCC, PROX):
        ei = out[et].edge_index
        assert ei.numel() == 0 or int(ei.max()) < out[LANE].num_nodes
        assert out[et].visited.numel() == ei.shape[1]


def test_a_short_training_run_with_every_augmentation_on(demo_cache, tmp_path):
    import json
    from dataclasses import replace

    from tests.training.test_training import QUICK
    from xhgp.training.train import train

    aug = PerceptionAugmentation(
        lane_dropout=0.5, path_node_dropout=0.3, agent_dropout=0.5, history_noise=0.5
    )
    best = train(replace(QUICK, epochs=1, augment=aug), tmp_path, progress=False)
    rows = json.loads((tmp_path / "log.json").read_text())
    assert rows[0]["train_min_ade"] > 0 and best["val_minADE_5"] > 0


@pytest.mark.parametrize("turns", [False, True], ids=["straight bridges", "lost turns bridged too"])
def test_with_the_gaps_bridged_the_target_walks_each_bridge_that_carries_the_recorded_path(batch, turns):
    aug = PerceptionAugmentation(path_node_dropout=1.0)  # one node of each recorded path, not its first
    seed = torch.Generator().manual_seed(1)
    cut = augment_perception(batch, aug, torch.Generator().manual_seed(1))
    bridged = augment_perception(batch, aug, seed, bridge_gaps_m=45.0, bridge_turns=turns)
    assert torch.equal(cut[LANE].x, bridged[LANE].x)  # the same nodes lost
    full, cut_paths, bridged_paths = _paths_by_pose(batch), _paths_by_pose(cut), _paths_by_pose(bridged)
    walked_a_bridge = 0
    n_edges = cut[SUCC].edge_index.shape[1]
    for g, (recorded, short, long) in enumerate(zip(full, cut_paths, bridged_paths, strict=True)):
        kept = [key for key in recorded if key in {_lane_key(x) for x in bridged[LANE].x}]
        assert long[: len(short)] == short, g  # the cut target, then as far as bridges carry it
        assert long == kept[: len(long)], g  # only the recorded path's perceived nodes, in order
        walked_a_bridge += len(long) > len(short)
    assert walked_a_bridge > 0  # 3 of the 7 demo paths here cut before their last node
    assert bridged[SUCC].visited[n_edges:].any()  # the walked bridges are the appended edges
    assert int(bridged[LANE].goal.sum()) == int(cut[LANE].goal.sum())  # one goal a graph with a target


def test_with_the_gaps_bridged_a_complete_batch_keeps_its_labels(batch):
    out = augment_perception(batch, PerceptionAugmentation(), torch.Generator().manual_seed(0), 45.0)
    assert torch.equal(out[LANE].goal, batch[LANE].goal)
    assert out[SUCC].visited[: batch[SUCC].visited.shape[0]].equal(batch[SUCC].visited)
    assert not out[SUCC].visited[batch[SUCC].visited.shape[0] :].any()
