"""Extraction on the demo town, checked against the devkit directly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.prediction import PredictHelper

from xhgp.constants import HISTORY_FRAMES
from xhgp.data.nuscenes import SceneExtractor
from xhgp.data.scene import LANE_POSES, node_type_of
from xhgp.errors import UserError
from xhgp.synth.situations import DatasetView, right_turn_at_t_junction


def test_focal_history_and_future_equal_the_devkit_in_agent_frame(demo_extractor, demo_scenes):
    helper = demo_extractor.helper
    for s in demo_scenes:
        past = helper.get_past_for_agent(
            s.instance_token, s.sample_token, 2, in_agent_frame=True
        )  # newest first
        n = len(past)
        np.testing.assert_allclose(
            s.focal.history[HISTORY_FRAMES - 1 - n : HISTORY_FRAMES - 1, :2], past[::-1], atol=1e-9
        )
        np.testing.assert_allclose(s.focal.history[-1, :2], [0.0, 0.0], atol=1e-9)
        assert s.focal.history_mask[-1] and s.focal.history_mask.sum() == n + 1
        np.testing.assert_allclose(
            s.focal.future, helper.get_future_for_agent(s.instance_token, s.sample_token, 6, True), atol=1e-9
        )
        v = helper.get_velocity_for_agent(s.instance_token, s.sample_token)
        assert s.focal.history[-1, 2] == pytest.approx(0.0 if math.isnan(v) else v)


def test_other_agents_match_the_devkit_and_lie_in_the_region(demo_extractor, demo_scenes):
    helper = demo_extractor.helper
    checked = 0
    for s in demo_scenes:
        for a in s.agents:
            assert a.category.startswith(("vehicle.", "human."))
            assert a.node_type == node_type_of(a.category)
            xy = a.history[a.history_mask, :2]
            inside = (xy[:, 0] >= -50) & (xy[:, 0] <= 50) & (xy[:, 1] >= -20) & (xy[:, 1] <= 80)
            assert inside.any()
            ann = helper.get_sample_annotation(a.instance_token, s.sample_token)
            np.testing.assert_allclose(
                s.to_local(np.asarray(ann["translation"][:2])), a.history[-1, :2], atol=1e-9
            )
            checked += 1
    assert checked > 100


def test_lane_graph_follows_the_map(demo_root, demo_scenes):
    nusc_map = NuScenesMap(str(demo_root), "singapore-onenorth")
    for s in demo_scenes:
        ids = {n.node_id for n in s.lanes}
        assert ids == set(range(len(s.lanes)))
        for n in s.lanes:
            assert 1 <= len(n.poses) <= LANE_POSES and n.flags.shape == (len(n.poses), 4)
            steps = np.hypot(*np.diff(n.poses[:, :2], axis=0).T)
            assert np.all(steps < 1.05)  # poses about 1 m apart
            for m in n.successors:
                succ = s.lanes[m]
                assert (
                    np.hypot(*(succ.poses[0, :2] - n.poses[-1, :2])) < 1.5
                )  # joins, within one pose spacing
                if succ.source_token != n.source_token:
                    assert succ.source_token in nusc_map.get_outgoing_lane_ids(n.source_token)
            for m in n.proximal:
                assert n.node_id in s.lanes[m].proximal  # symmetric
                gap = np.min(
                    np.hypot(*(n.poses[:, None, :2] - s.lanes[m].poses[None, :, :2]).transpose(2, 0, 1))
                )
                assert gap <= 4.0
    flags = np.concatenate([n.flags for s in demo_scenes for n in s.lanes])
    assert flags.any(axis=0).all()  # stop lines, turn stops, crosswalks and traffic lights all appear


def test_unknown_token_is_a_clear_error(demo_extractor):
    with pytest.raises(UserError, match="unknown prediction token"):
        demo_extractor.scene("nope_nope")


def test_traversal_of_a_right_turn_follows_the_right_turn_connector(demo_nusc, demo_extractor, demo_tokens):
    view = DatasetView.open(demo_nusc)
    token = next(t for t in demo_tokens if right_turn_at_t_junction(view, *t.split("_")))
    s = demo_extractor.scene(token)
    seq = s.traversal.node_sequence
    assert len(seq) >= 2 and s.traversal.initial_nodes
    connectors = {r["token"] for r in view.nusc_map.lane_connector}
    turned = []
    for i in seq:
        node = s.lanes[i]
        if node.source_token in connectors:
            turned.append(math.remainder(node.poses[-1, 2] - node.poses[0, 2], 2 * math.pi))
    assert turned, "the traversal crosses the junction on a lane connector"
    assert min(turned) < -0.5  # a right turn: yaw decreases (clockwise) along the connector
    for a, b in s.traversal.edges:
        assert b in s.lanes[a].successors or b in s.lanes[a].proximal


def test_remembered_kinematics_are_the_devkits_in_any_order(demo_nusc, demo_tokens):
    plain = PredictHelper(demo_nusc)
    extractor = SceneExtractor(demo_nusc)
    pairs = [
        (ann["instance_token"], ann["sample_token"])
        for token in demo_tokens[::50]
        for ann in plain.get_annotations_for_sample(token.split("_")[1])
    ]
    assert len(pairs) > 100
    for instance, sample in [*pairs, *reversed(pairs)]:  # the second pass reads what the first remembered
        expected = np.nan_to_num(
            [
                plain.get_velocity_for_agent(instance, sample),
                plain.get_acceleration_for_agent(instance, sample),
                plain.get_heading_change_rate_for_agent(instance, sample),
            ],
            nan=0.0,
        )
        assert extractor.helper.kinematics(instance, sample) == tuple(expected)


def test_a_scene_does_not_depend_on_what_was_extracted_before(demo_nusc, demo_tokens):
    tokens = demo_tokens[::60][:6]
    forward = [SceneExtractor(demo_nusc).scene(t).to_json() for t in tokens]
    shared = SceneExtractor(demo_nusc)
    backward = [shared.scene(t).to_json() for t in reversed(tokens)]
    assert backward[::-1] == forward


def test_each_agent_carries_its_annotations_attribute_now_and_the_graph_its_code(demo_nusc, demo_scenes):
    from xhgp.data.agent_attributes import ATTRIBUTE_NAMES, attribute_code
    from xhgp.graph import build_heterograph, graph_agents

    seen = set()
    for s in demo_scenes:
        for a in (s.focal, *s.agents):
            ann = next(
                demo_nusc.get("sample_annotation", t)
                for t in demo_nusc.get("sample", s.sample_token)["anns"]
                if demo_nusc.get("sample_annotation", t)["instance_token"] == a.instance_token
            )
            names = [demo_nusc.get("attribute", t)["name"] for t in ann["attribute_tokens"]]
            assert a.attribute == (names[0] if names else "")
            seen.add(a.attribute)
        graph = build_heterograph(s)
        for node_type, agents in graph_agents(s).items():
            assert graph[node_type].attribute.tolist() == [attribute_code(a.attribute) for a in agents]
    assert {"vehicle.moving", "vehicle.parked", "vehicle.stopped"} <= seen <= set(ATTRIBUTE_NAMES)
