"""Lane nodes and agents keep their stable ids through edits that renumber the graph or change its agents."""

from __future__ import annotations

import numpy as np
import pytest

from dsl.compiler import SceneProvider, compile_file
from xhgp.inference import InferenceInput, predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint

TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"


def compiled(tmp_path, edits: str):
    path = tmp_path / "s.yaml"
    path.write_text(
        f"version: 1\nname: ids\nscene: {{token: {TOKEN}}}\nseed: 5\n"
        f"checks: {{focal_without_lane: ignore, overlap: ignore}}\nedits:\n{edits}"
    )
    return compile_file(path, SceneProvider())[0]


@pytest.mark.parametrize(
    "edits",
    [
        "  - {op: drop_lanes, on_focal_path: {first: 2}}\n",
        "  - {op: lane_recall, recall: 60 %}\n",
        "  - {op: drop_lanes, ids: [0, 3, 7]}\n",
    ],
)
def test_lane_nodes_keep_their_keys_and_geometry_when_others_are_dropped(edits, tmp_path, demo_cache):
    c = compiled(tmp_path, edits)
    before = {n.key: n for n in c.base.lanes}
    after = {n.key: n for n in c.scene.lanes}
    assert len(after) < len(before) and set(after) <= set(before)
    renumbered = [k for k in after if after[k].node_id != before[k].node_id]
    assert renumbered  # ids moved, keys did not
    for key, node in after.items():
        np.testing.assert_array_equal(node.poses, before[key].poses)
        succ_keys = {c.scene.lanes[i].key for i in node.successors}
        assert succ_keys == {c.base.lanes[i].key for i in before[key].successors} & set(after)
    model = load_checkpoint(SHIPPED_CHECKPOINT)[0]
    p = predict_samples(model, [InferenceInput(c.scene, c.graph, c.base.token)], samples=100)[0]
    assert {k for seq, _ in p.traversals for k in seq} <= set(after)
    assert set(p.attention[0].types["lane"].nodes) == set(after)
    assert {s for s, _ in p.edge_probabilities} <= set(after)


def test_agents_keep_their_tokens_through_insert_and_remove(tmp_path, demo_cache):
    c = compiled(
        tmp_path,
        "  - {op: remove_agents, agents: {category: 'vehicle.*', role: other, nearest: 1}}\n"
        "  - {op: insert_agent, id: stopped_car, category: vehicle.car, placement: "
        "{ahead_of: {agent: focal, distance: 15 m}}}\n",
    )
    before = {a.instance_token for a in c.base.agents}
    after = {a.instance_token for a in c.scene.agents}
    assert "stopped_car" in after and c.edited_agents == {"stopped_car": "inserted"}
    removed = before - after
    assert len(removed) == 1 and after - {"stopped_car"} == before - removed
    model = load_checkpoint(SHIPPED_CHECKPOINT)[0]
    p = predict_samples(model, [InferenceInput(c.scene, c.graph, c.base.token)], samples=100)[0]
    vehicles = p.attention[0].types["vehicle"].nodes
    assert vehicles[0] == c.scene.focal.instance_token and "stopped_car" in vehicles
    assert not removed & set(vehicles)
