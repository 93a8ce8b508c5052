"""Scene: exact JSON round trip, and agent-frame <-> global transforms that agree with the devkit."""

from __future__ import annotations

import numpy as np
import pytest
from nuscenes.prediction.helper import convert_global_coords_to_local, convert_local_coords_to_global

from tests import scene_builders as sb
from xhgp.data.scene import Scene


def test_json_round_trip_is_exact_for_a_built_scene():
    s = sb.t_junction()
    s = sb.scene(s.lanes, [sb.agent("a", 3.0, 7.25, speed=1.0 / 3.0)])
    text = s.to_json()
    back = Scene.from_json(text)
    assert back.to_json() == text
    np.testing.assert_array_equal(back.agents[0].history, s.agents[0].history)
    assert back.agents[0].history.dtype == np.float64 and back.lanes[0].flags.dtype == bool


def test_json_round_trip_is_exact_for_extracted_scenes(demo_scenes):
    for s in demo_scenes:
        back = Scene.from_json(s.to_json())
        assert back.to_json() == s.to_json()
        np.testing.assert_array_equal(back.focal.future, s.focal.future)
        assert [n.successors for n in back.lanes] == [n.successors for n in s.lanes]


def test_wrong_schema_version_is_refused():
    data = sb.straight_road().to_dict()
    data["schema_version"] = 99
    with pytest.raises(ValueError, match="schema version"):
        Scene.from_dict(data)


def test_to_global_matches_the_devkit_transform():
    s = sb.straight_road()
    local = np.array([[0.0, 10.0], [3.0, -2.0], [-7.5, 40.0]])
    translation = (*s.focal.translation, 0.0)
    expected = convert_local_coords_to_global(local, translation, s.focal.rotation)
    np.testing.assert_allclose(s.to_global(local), expected, atol=1e-9)
    np.testing.assert_allclose(
        convert_global_coords_to_local(expected, translation, s.focal.rotation), local, atol=1e-9
    )
    np.testing.assert_allclose(s.to_local(s.to_global(local)), local, atol=1e-9)
    many = np.random.default_rng(0).normal(size=(10, 12, 2)) * 20  # [K, 12, 2] modes keep their shape
    assert s.to_global(many).shape == (10, 12, 2)
    np.testing.assert_allclose(
        s.to_global(many)[3], convert_local_coords_to_global(many[3], translation, s.focal.rotation)
    )
