"""The typed edit ops: one class per `op` of the schema, each parsed once with its quantities in SI units and
its location, every op applied by exactly one registered function, and problems that need no Scene found
when the file is parsed, located, alongside the problems of the other edits."""

from __future__ import annotations

import math

import pytest

import dsl.edits  # noqa: F401  (registers every edit)
from dsl.compiler import compile_file
from dsl.edit_ops import AlongFrom, OnCrosswalk, Point
from dsl.edits.drop_edges import DropEdges
from dsl.edits.drop_lanes import DropLanes
from dsl.edits.insert_agent import ConstantSpeed, CopyOf, InsertAgent, ThroughWaypoints
from dsl.edits.modify_trajectory import ModifyTrajectory
from dsl.edits.registry import EDIT_TYPES, GRAPH_EDITS, SCENE_EDITS
from dsl.scenario import Scenario
from dsl.sweeps import expand
from dsl.validate import schema
from dsl.world import PERCEPTION_OPS
from xhgp.problems import ScenarioError
from xhgp.yaml_source import parse_yaml

TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"


def _edits(edits_yaml: str) -> Scenario:
    text = f"version: 1\nscene: {{token: {TOKEN}}}\nedits:\n{edits_yaml}"
    [variant] = expand(parse_yaml(text, "ops.yaml"))
    return Scenario.of(variant)


def test_every_op_of_the_schema_has_one_type_and_one_function():
    ops = set(schema()["$defs"]["edit"]["properties"]["op"]["enum"])
    assert set(EDIT_TYPES) == ops
    assert set(SCENE_EDITS) | set(GRAPH_EDITS) == ops and not set(SCENE_EDITS) & set(GRAPH_EDITS)
    assert set(GRAPH_EDITS) == {DropEdges.op}
    assert {"lane_recall", "agent_recall", "drop_lanes", "history_noise", "drop_edges"} == PERCEPTION_OPS


def test_quantities_are_parsed_once_into_si_units():
    s = _edits(
        "  - op: insert_agent\n"
        "    id: bike\n"
        "    category: vehicle.bicycle\n"
        "    size: {length: 180 cm}\n"
        "    placement: {ahead_of: {agent: focal, distance: 0.03 km, along: straight}, lateral_offset: -1 m}\n"
        "    motion: {constant_speed: 18 km/h}\n"
        "  - op: modify_trajectory\n"
        "    agents: {token: bike}\n"
        "    rotate: 90 deg\n"
        "    shift: {x: 2 m, frame: global}\n"
        "    shift_time: 1 s\n"
        "  - {op: drop_lanes, on_focal_path: {first: 2}, radius: {distance: 5 m}}\n"
    )
    assert not s.problems
    insert, modify, drop = s.edits
    assert isinstance(insert, InsertAgent) and insert.id == "bike" and insert.path == ("edits", 0)
    assert insert.size == (None, pytest.approx(1.8), None)  # width and height: the category's box
    assert insert.placement.where == AlongFrom("focal", pytest.approx(30.0), True, "straight")
    assert insert.placement.lateral_offset == -1.0
    assert insert.motion == ConstantSpeed(pytest.approx(5.0))
    assert str(insert.location) == "ops.yaml:4:5"
    assert isinstance(modify, ModifyTrajectory) and modify.rotate == pytest.approx(math.pi / 2)
    assert modify.shift == Point(2.0, 0.0, "global") and modify.shift_time == 1.0
    assert modify.changes == ["shift_time", "rotate", "shift"]  # the file keys, in the order applied
    assert isinstance(drop, DropLanes) and drop.on_focal_path == 2 and drop.radius.around == "focal"


def test_motions_and_placements_are_typed():
    s = _edits(
        "  - op: insert_agent\n"
        "    category: human.pedestrian.adult\n"
        "    placement: {on_crosswalk: {from: left}}\n"
        "    motion: {waypoints: [{t: -2 s, x: 0, y: 0}, {t: 0 s, x: 1, y: 0, frame: global}]}\n"
        "  - op: insert_agent\n"
        "    category: vehicle.car\n"
        "    placement: {at: {x: 3, y: 4}}\n"
        "    motion: {copy_of: {agent: focal, shift: {y: 2 m}}}\n"
    )
    walker, car = s.edits
    assert walker.placement.where == OnCrosswalk("focal", 40.0, "left")
    assert isinstance(walker.motion, ThroughWaypoints) and walker.motion.waypoints[1].frame == "global"
    assert car.motion == CopyOf("focal", Point(0.0, 2.0))


@pytest.mark.parametrize(
    ("edit", "line", "message"),
    [
        ("  - {op: lane_recall, recall: 1.5}", 4, "recall must be between 0 and 1"),
        ("  - {op: history_noise, std: 2 s}", 4, "std"),
        ("  - {op: drop_lanes}", 4, "drop_lanes needs ids, radius, on_focal_path or random"),
        ("  - op: modify_trajectory\n    agents: {token: x}", 4, "needs at least one change"),
        ("  - op: modify_trajectory\n    agents: {token: x}\n    shift_time: 0.3 s", 6, "2 Hz grid"),
        (
            "  - op: insert_agent\n    category: vehicle.car\n    placement: {on_path_of: {agent: focal, at: 7 s}}",
            6,
            "time outside the recorded future",
        ),
        (
            "  - op: insert_agent\n    category: vehicle.car\n    placement: {at: {x: 0, y: 0}}\n"
            "    motion: {waypoints: [{t: -1 s, x: 0, y: 0}, {t: 0 s, x: 1, y: 0}]}",
            7,
            "waypoints must cover the history",
        ),
    ],
)
def test_a_problem_that_needs_no_scene_is_found_when_parsed_and_located(edit, line, message):
    s = _edits(edit + "\n")
    assert s.edits == ()
    [problem] = s.problems
    assert f"ops.yaml:{line}:" in str(problem) and message in str(problem)


def test_an_edit_that_does_not_parse_is_reported_with_the_problems_of_the_others(tmp_path, provider):
    path = tmp_path / "two.yaml"
    path.write_text(
        f"version: 1\nscene: {{token: {TOKEN}}}\nedits:\n"
        "  - {op: lane_recall, recall: 3 m}\n"  # a length where a fraction belongs: found when parsed
        "  - op: remove_agents\n    agents: {token: zzz}\n"  # an unknown agent: found when applied
    )
    with pytest.raises(ScenarioError) as exc:
        compile_file(path, provider)
    text = str(exc.value)
    assert "two.yaml:4:" in text and "two.yaml:6:" in text and "candidates:" in text
