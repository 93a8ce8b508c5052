"""Plausibility of compiled Scenes: off the map, off-road, overlaps, kinematics, a focal agent left without a
lane - each located at the edit that caused it."""

from __future__ import annotations

import numpy as np
import pytest

from dsl.compiler import SceneProvider, compile_file
from dsl.plausibility import check_scene
from tests import scene_builders as sb
from tests.dsl.helpers import run_edit
from xhgp.problems import ScenarioError
from xhgp.yaml_source import parse_yaml

SOURCE = parse_yaml("version: 1\nedits:\n  - {op: a}\n  - {op: b}\n", "p.yaml")
TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"


class Areas:
    """A map whose drivable area and walkways are given as predicates; everything is within the canvas."""

    def __init__(self, drivable=lambda xy: True, walkable=lambda xy: False, distance=0.0):
        self.drivable, self.walkable, self.distance = drivable, walkable, distance

    def on_canvas(self, xy):
        return True

    def on_drivable(self, xy):
        return self.drivable(xy)

    def on_walkable(self, xy):
        return self.walkable(xy)

    def distance_to_map(self, xy):
        return self.distance


def _checks(base, edited, moved, severity=None, areas=None, lane_edit=None):
    return {
        p.message.split(":")[0]: p.severity
        for p in check_scene(base, edited, moved, SOURCE, severity or {}, areas or Areas(), lane_edit)
    }


def test_an_inserted_agent_overlapping_another_is_an_error_by_default():
    base = sb.straight_road()
    edited = run_edit(base, "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 0.5, y: 1.0}}\n")
    assert _checks(base, edited, {"inserted0": 0}) == {"overlap": "error"}
    assert _checks(base, edited, {"inserted0": 0}, {"overlap": "warning"}) == {"overlap": "warning"}
    assert _checks(base, edited, {"inserted0": 0}, {"overlap": "ignore"}) == {}


def test_overlaps_already_in_the_factual_scene_are_not_blamed_on_the_edit():
    base = sb.scene(sb.straight_road().lanes, [sb.agent("a", 0.3, 0.5), sb.agent("b", 8.0, 8.0)])
    edited = run_edit(base, "op: modify_trajectory\nagents: {token: b}\nshift: {x: 1 m}\n")
    assert _checks(base, edited, {"b": 0}) == {}


def test_kinematics_beyond_the_category_limits():
    base = sb.straight_road()
    fast = run_edit(
        base,
        "op: insert_agent\ncategory: human.pedestrian.adult\nplacement: {at: {x: 20, y: 20}}\n"
        "motion: {constant_speed: 30 km/h}\n",
    )
    assert _checks(base, fast, {"inserted0": 0}) == {"kinematics": "warning"}
    slow = run_edit(
        base,
        "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 20, y: 20}}\n"
        "motion: {constant_speed: 30 km/h}\n",
    )
    assert _checks(base, slow, {"inserted0": 0}) == {}


def test_non_finite_histories_are_always_errors():
    base = sb.straight_road()
    edited = run_edit(base, "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 20, y: 20}}\n")
    bad = edited.agents[-1]
    bad.history[2, 2] = np.nan
    assert _checks(base, edited, {"inserted0": 0}, {"kinematics": "ignore"}) == {"kinematics": "error"}


def test_off_road_and_off_map_for_vehicles_and_pedestrians():
    base = sb.straight_road()
    car = run_edit(base, "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 20, y: 20}}\n")
    walker = run_edit(
        base, "op: insert_agent\ncategory: human.pedestrian.adult\nplacement: {at: {x: 20, y: 20}}\n"
    )
    grass = Areas(drivable=lambda xy: False, distance=3.0)
    assert _checks(base, car, {"inserted0": 0}, areas=grass) == {"off_road": "warning"}
    assert _checks(base, car, {"inserted0": 0}, areas=Areas()) == {}
    assert _checks(base, walker, {"inserted0": 0}, areas=grass) == {"off_road": "warning"}
    assert (
        _checks(
            base, walker, {"inserted0": 0}, areas=Areas(drivable=lambda xy: False, walkable=lambda xy: True)
        )
        == {}
    )
    nowhere = Areas(drivable=lambda xy: False, distance=500.0)
    assert _checks(base, car, {"inserted0": 0}, areas=nowhere) == {"off_map": "error"}
    assert _checks(base, walker, {"inserted0": 0}, areas=nowhere) == {"off_map": "error"}
    assert _checks(base, walker, {"inserted0": 0}, {"off_map": "warning"}, nowhere) == {"off_map": "warning"}


def test_dropping_the_focal_lane_is_reported_at_the_lane_edit():
    base = sb.straight_road()
    edited = run_edit(base, "op: drop_lanes\nradius: {distance: 6 m}\n")
    assert _checks(base, edited, {}, lane_edit=1) == {"focal_without_lane": "warning"}
    assert _checks(base, edited, {}, {"focal_without_lane": "error"}, lane_edit=1) == {
        "focal_without_lane": "error"
    }
    problem = check_scene(base, edited, {}, SOURCE, {}, Areas(), 1)[0]
    assert problem.path == ("edits", 1) and problem.line == 4


@pytest.mark.parametrize(
    ("placement", "category"),
    [
        ("{at: {x: -5000 m, y: -5000 m, frame: global}}", "human.pedestrian.adult"),
        ("{ahead_of: {agent: focal, distance: 500 m, along: straight}}", "human.pedestrian.adult"),
        ("{at: {x: 2 km, y: 0 m}}", "vehicle.car"),
    ],
)
def test_agents_off_the_demo_map_are_errors_at_their_edit(placement, category, tmp_path, demo_cache):
    path = tmp_path / "off.yaml"
    path.write_text(
        f"version: 1\nname: offmap\nscene: {{token: {TOKEN}}}\nedits:\n"
        f"  - {{op: remove_agents, agents: {{token: zzzz, allow_empty: true}}}}\n"
        f"  - op: insert_agent\n    category: {category}\n    placement: {placement}\n"
    )
    with pytest.raises(ScenarioError) as exc:
        compile_file(path, SceneProvider())
    text = str(exc.value)
    assert "off.yaml:6:5: error: edits[1]: off_map:" in text, text
