"""An edit that changes nothing leaves the Scene, the graph and the prediction bit-identical (issue 12)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from dsl.compiler import compile_file
from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES, NODE_TYPES
from xhgp.inference import InferenceInput, predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint

TOKENS = (
    "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5",  # moving car, cyclist near a junction
    "ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5",  # agents with unobserved frames
)
IDENTITY_EDITS = {
    "shift 0": "{op: modify_trajectory, agents: {role: other}, shift: {x: 0 m, y: 0 m}}",
    "shift 0 global": "{op: modify_trajectory, agents: {role: other}, shift: {x: 0 m, y: 0 m, frame: global}}",
    "rotate 0": "{op: modify_trajectory, agents: {role: other}, rotate: 0 deg}",
    "scale_speed 1": "{op: modify_trajectory, agents: {role: other}, scale_speed: 1}",
    "shift_time 0": "{op: modify_trajectory, agents: {role: other}, shift_time: 0 s}",
    "focal shift 0": "{op: modify_trajectory, agents: {role: focal}, shift: {x: 0, y: 0}}",
    "lane_recall 100 %": "{op: lane_recall, recall: 100 %}",
    "agent_recall 100 %": "{op: agent_recall, recall: 100 %}",
    "history_noise 0": "{op: history_noise, std: 0 m}",
    "drop_lanes none": "{op: drop_lanes, radius: {distance: 0 m, around: focal}}",
    "drop_edges 0 %": "{op: drop_edges, relation: v2v, fraction: 0 %}",
}


def _content(scene) -> dict:
    data = json.loads(scene.to_json())
    data.pop("provenance")
    return data


@pytest.fixture(scope="module")
def model():
    return load_checkpoint(SHIPPED_CHECKPOINT)[0]


@pytest.mark.parametrize("token", TOKENS)
@pytest.mark.parametrize("edit", IDENTITY_EDITS)
def test_identity_edit_changes_nothing(edit, token, provider, model, tmp_path):
    path = tmp_path / "identity.yaml"
    path.write_text(
        f"version: 1\nname: identity\nscene: {{token: {token}}}\nchecks: {{focal_without_lane: ignore}}\n"
        f"edits:\n  - {IDENTITY_EDITS[edit]}\n"
    )
    compiled = compile_file(path, provider)[0]
    assert _content(compiled.scene) == _content(compiled.base)
    assert compiled.edited_agents == {}
    factual_graph = build_heterograph(compiled.base)
    for nt in NODE_TYPES:
        assert torch.equal(compiled.graph[nt].x, factual_graph[nt].x)
        assert torch.equal(compiled.graph[nt].mask, factual_graph[nt].mask)
    for et in EDGE_TYPES:
        assert torch.equal(compiled.graph[et].edge_index, factual_graph[et].edge_index)
    factual, edited = predict_samples(
        model,
        [InferenceInput(compiled.base), InferenceInput(compiled.scene, compiled.graph, compiled.base.token)],
        samples=200,
    )
    np.testing.assert_array_equal(edited.modes, factual.modes)
    np.testing.assert_array_equal(edited.probabilities, factual.probabilities)
    assert edited.traversals == factual.traversals
