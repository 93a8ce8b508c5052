"""Plausibility of compiled Scenes: overlaps, kinematics, off-road, a focal agent left without a lane."""

from __future__ import annotations

from dsl.plausibility import check_scene
from dsl.source import parse_yaml
from tests import scene_builders as sb
from tests.dsl.helpers import run_edit

SOURCE = parse_yaml("version: 1\nedits: []\n", "p.yaml")


def _checks(base, edited, moved, severity=None, on_drivable=None):
    return {
        p.message.split(":")[0]: p.severity
        for p in check_scene(base, edited, moved, SOURCE, severity or {}, on_drivable)
    }


def test_an_inserted_agent_overlapping_another_is_an_error_by_default():
    base = sb.straight_road()
    edited = run_edit(base, "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 0.5, y: 1.0}}\n")
    assert _checks(base, edited, {"inserted0"}) == {"overlap": "error"}
    assert _checks(base, edited, {"inserted0"}, {"overlap": "warning"}) == {"overlap": "warning"}
    assert _checks(base, edited, {"inserted0"}, {"overlap": "ignore"}) == {}


def test_overlaps_already_in_the_factual_scene_are_not_blamed_on_the_edit():
    base = sb.scene(sb.straight_road().lanes, [sb.agent("a", 0.3, 0.5), sb.agent("b", 8.0, 8.0)])
    edited = run_edit(base, "op: modify_trajectory\nagents: {token: b}\nshift: {x: 1 m}\n")
    assert _checks(base, edited, {"b"}) == {}


def test_kinematics_beyond_the_category_limits():
    base = sb.straight_road()
    fast = run_edit(base, "op: insert_agent\ncategory: human.pedestrian.adult\nplacement: {at: {x: 20, y: 20}}\n"
                    "motion: {constant_speed: 30 km/h}\n")  # fmt: skip
    assert _checks(base, fast, {"inserted0"}) == {"kinematics": "warning"}
    slow = run_edit(
        base,
        "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 20, y: 20}}\nmotion: {constant_speed: 30 km/h}\n",
    )
    assert _checks(base, slow, {"inserted0"}) == {}


def test_off_road_uses_the_map_and_only_for_vehicles():
    base = sb.straight_road()
    car = run_edit(base, "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 20, y: 20}}\n")
    assert _checks(base, car, {"inserted0"}, on_drivable=lambda xy: False) == {"off_road": "warning"}
    assert _checks(base, car, {"inserted0"}, on_drivable=lambda xy: True) == {}
    walker = run_edit(
        base, "op: insert_agent\ncategory: human.pedestrian.adult\nplacement: {at: {x: 20, y: 20}}\n"
    )
    assert _checks(base, walker, {"inserted0"}, on_drivable=lambda xy: False) == {}


def test_dropping_the_focal_lane_is_reported():
    base = sb.straight_road()
    edited = run_edit(base, "op: drop_lanes\nradius: {distance: 6 m}\n")
    assert _checks(base, edited, set()) == {"focal_without_lane": "warning"}
    assert _checks(base, edited, set(), {"focal_without_lane": "error"}) == {"focal_without_lane": "error"}
