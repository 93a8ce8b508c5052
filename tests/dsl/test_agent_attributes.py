"""Edits and nuScenes' attribute of the agents they make or move: an inserted stopped vehicle is parked unless
the scenario says otherwise, an agent an edit sets moving or stops is annotated as it now moves."""

from __future__ import annotations

import dataclasses

import pytest

import tests.scene_builders as sb
from dsl.context import EditFailed
from dsl.validate import validate
from tests.dsl.helpers import run_edit
from xhgp.data.agent_attributes import (
    ATTRIBUTE_CODES,
    ATTRIBUTE_NAMES,
    attribute_after_motion,
    attribute_code,
    check_attribute,
)
from xhgp.yaml_source import parse_yaml

AHEAD = "placement: {ahead_of: {agent: focal, distance: 10 m, along: lane}}\n"


def test_codes_are_one_per_devkit_name_and_nought_for_unknown():
    assert ATTRIBUTE_CODES == len(ATTRIBUTE_NAMES) + 1 == 9
    assert [attribute_code(n) for n in ATTRIBUTE_NAMES] == list(range(1, 9))
    assert attribute_code("") == attribute_code("vehicle.flying") == 0


def test_an_inserted_stopped_vehicle_is_parked_a_moving_one_moving_and_a_walker_by_its_motion():
    road = sb.straight_road()
    parked = run_edit(road, "op: insert_agent\nid: c\ncategory: vehicle.car\n" + AHEAD).agents[-1]
    moving = run_edit(
        road, "op: insert_agent\nid: c\ncategory: vehicle.car\n" + AHEAD + "motion: {constant_speed: 8 m/s}\n"
    ).agents[-1]
    walker = run_edit(
        road, "op: insert_agent\nid: w\ncategory: human.pedestrian.adult\nplacement: {at: {x: 4, y: 6}}\n"
    ).agents[-1]
    bike = run_edit(
        road,
        "op: insert_agent\nid: b\ncategory: vehicle.bicycle\nplacement: {at: {x: 3, y: 5, yaw: 0 deg}}\n"
        "motion: {constant_speed: 5 m/s}\n",
    ).agents[-1]
    assert (parked.attribute, moving.attribute) == ("vehicle.parked", "vehicle.moving")
    assert (walker.attribute, bike.attribute) == ("pedestrian.standing", "cycle.with_rider")


def test_a_scenario_may_say_the_inserted_car_waits_with_an_intent_to_move():
    s = run_edit(
        sb.straight_road(),
        "op: insert_agent\nid: c\ncategory: vehicle.car\n" + AHEAD + "attribute: vehicle.stopped\n",
    )
    assert s.agents[-1].attribute == "vehicle.stopped"


def test_an_attribute_of_another_category_is_refused_where_it_is_written():
    with pytest.raises(EditFailed, match=r"'pedestrian\.moving' is not one a vehicle\.car can have"):
        run_edit(
            sb.straight_road(),
            "op: insert_agent\nid: c\ncategory: vehicle.car\n" + AHEAD + "attribute: pedestrian.moving\n",
        )
    assert check_attribute("vehicle.flying", "vehicle.car").startswith("unknown attribute 'vehicle.flying'")


def test_an_unknown_attribute_name_is_a_schema_problem_at_its_line():
    text = (
        "version: 1\nname: x\nscene: {token: a_b}\nedits:\n  - op: insert_agent\n    category: vehicle.car\n"
        "    placement: {ahead_of: {agent: focal, distance: 10 m}}\n    attribute: vehicle.flying\n"
    )
    problems = validate(parse_yaml(text, "x.yaml"))
    assert [p.line for p in problems] == [8]
    assert "edits[0].attribute" in str(problems[0]) and 'found "vehicle.flying"' in str(problems[0])
    assert "vehicle.parked" in problems[0].expected


def test_an_agent_an_edit_stops_or_sets_moving_is_annotated_as_it_now_moves():
    car = dataclasses.replace(sb.agent("car", 0.0, 15.0, speed=6.0), attribute="vehicle.moving")
    stopped = run_edit(sb.scene([], [car]), "op: modify_trajectory\nagents: {token: car}\nscale_speed: 0\n")
    assert stopped.agents[0].attribute == "vehicle.stopped"
    parked = dataclasses.replace(sb.agent("car", 3.0, 15.0), attribute="vehicle.parked")
    shifted = run_edit(
        sb.scene([], [parked]), "op: modify_trajectory\nagents: {token: car}\nshift: {x: 1 m, y: 0 m}\n"
    )
    assert shifted.agents[0].attribute == "vehicle.parked"  # still standing: still parked
    assert attribute_after_motion("vehicle.parked", "vehicle.car", moving=True) == "vehicle.moving"
    assert attribute_after_motion("pedestrian.moving", "human.pedestrian.adult", moving=False) == (
        "pedestrian.standing"
    )
    assert (
        attribute_after_motion("cycle.without_rider", "vehicle.bicycle", moving=True) == "cycle.without_rider"
    )
