"""Selectors and agent references on hand-built Scenes; binding errors that name the candidates."""

from __future__ import annotations

import pytest

from dsl.context import EditContext, EditFailed
from dsl.selectors import select
from tests import scene_builders as sb
from xhgp.yaml_source import parse_yaml


def _scene():
    return sb.scene(
        sb.straight_road().lanes,
        [
            sb.agent("aaa111", 0.0, 12.0),
            sb.agent("aaa222", 0.5, -8.0),
            sb.agent("bbb333", 30.0, 30.0, "vehicle.bicycle"),
            sb.agent("ccc444", -3.0, 4.0, "human.pedestrian.adult"),
            sb.agent("ddd555", 0.0, 25.0, speed=6.0),
        ],
    )


def _select(spec: dict, scene=None):
    ctx = EditContext(parse_yaml("version: 1\n", "t.yaml"), ("edits", 0), 0, "v")
    try:
        return [a.instance_token for a in select(scene or _scene(), spec, ctx, ("agents",))], ctx
    except EditFailed:
        return None, ctx


def test_tokens_prefixes_globs_and_roles():
    assert _select({"token": "bbb"})[0] == ["bbb333"]
    assert _select({"category": "human.pedestrian.*"})[0] == ["ccc444"]
    assert _select({"category": "vehicle.*", "role": "other"})[0] == ["aaa111", "aaa222", "bbb333", "ddd555"]
    assert _select({"role": "focal"})[0] == ["focal"]


def test_spatial_predicates_and_limits():
    assert _select({"within": {"distance": "13 m"}})[0] == ["aaa111", "aaa222", "ccc444"]
    assert _select({"ahead_of": "focal", "same_lane": True})[0] == ["aaa111", "ddd555"]
    assert _select({"behind": "focal"})[0] == ["aaa222"]
    assert _select({"ahead_of": "focal", "same_lane": True, "nearest": 1})[0] == ["aaa111"]
    assert _select({"static": True, "category": "vehicle.car"})[0] == ["aaa111", "aaa222"]
    assert _select({"on_focal_path": True})[0] == ["aaa111", "ddd555"]  # the focal future runs up to y = 30 m


def test_ambiguous_and_unknown_tokens_name_the_candidates():
    result, ctx = _select({"token": "aaa"})
    assert result is None and "ambiguous" in ctx.problems[0].message and "aaa111" in ctx.problems[0].found
    result, ctx = _select({"token": "bbb334"})
    assert result is None and ctx.problems[0].suggestion == "bbb333"
    assert "candidates:" in ctx.problems[0].found


def test_empty_match_and_count_mismatch_are_errors_unless_allowed():
    result, ctx = _select({"category": "vehicle.truck"})
    assert (
        result is None and "matches no agent" in ctx.problems[0].message and "aaa111" in ctx.problems[0].found
    )
    assert _select({"category": "vehicle.truck", "allow_empty": True})[0] == []
    result, ctx = _select({"category": "vehicle.car", "count": 2})
    assert result is None and "matches 3 agents" in ctx.problems[0].message


@pytest.mark.parametrize(
    "spec", [{"within": {"distance": "ten metres"}}, {"within": {"distance": 5, "of": "nobody"}}]
)
def test_bad_values_inside_selectors_are_located(spec):
    result, ctx = _select(spec)
    assert result is None and ctx.problems[0].path[:3] == ("edits", 0, "agents")


def _scene_for_selectors():
    road = sb.straight_road()
    agents = [
        sb.agent("parked", 0.3, 12.0),  # on the focal lane, standing
        sb.agent("mover", 0.0, 25.0, speed=6.0),  # on the focal lane ahead, moving
        sb.agent("sidecar", 12.0, 5.0, speed=3.0),  # off the lane, moving
        sb.agent("walker", -3.0, 8.0, "human.pedestrian.adult", speed=1.2),
        sb.agent("bike", 6.0, -6.0, "vehicle.bicycle", speed=4.0),
    ]
    return sb.scene(road.lanes, agents)


@pytest.mark.parametrize(
    ("selector", "expected"),
    [
        ("{token: focal}", ["focal"]),
        ("{token: park}", ["parked"]),
        ("{role: other, category: 'vehicle.*'}", ["parked", "mover", "sidecar", "bike"]),
        ("{role: focal}", ["focal"]),
        ("{category: human.pedestrian.adult}", ["walker"]),
        ("{within: {distance: 10 m}}", ["walker", "bike"]),
        ("{ahead_of: focal}", ["parked", "mover", "sidecar", "walker"]),
        ("{behind: focal}", ["bike"]),
        ("{same_lane: true}", ["parked", "mover"]),
        ("{same_lane: false}", ["sidecar", "walker", "bike"]),
        ("{on_focal_path: true}", ["parked", "mover"]),
        ("{on_focal_path: false}", ["sidecar", "walker", "bike"]),
        ("{static: true}", ["parked"]),
        ("{static: false}", ["mover", "sidecar", "walker", "bike"]),
        ("{static: {max_displacement: 5 m}}", ["parked", "walker"]),
        ("{not: {category: 'vehicle.*'}}", ["walker"]),
        ("{category: 'vehicle.*', not: {static: true}}", ["mover", "sidecar", "bike"]),
        ("{nearest: 2}", ["walker", "bike"]),
        ("{nearest: 1, nearest_to: mover}", ["parked"]),
        ("{category: 'vehicle.*', count: 4}", ["parked", "mover", "sidecar", "bike"]),
    ],
)
def test_every_selector_key_against_a_hand_built_scene(selector, expected):
    import yaml

    scene = _scene_for_selectors()
    ctx = EditContext(parse_yaml("version: 1\n", "t.yaml"), ("edits", 0), 0, "v")
    chosen = select(scene, yaml.safe_load(selector), ctx, ("agents",))
    names = ["focal" if a is scene.focal else a.instance_token for a in chosen]
    assert sorted(names) == sorted(expected)
