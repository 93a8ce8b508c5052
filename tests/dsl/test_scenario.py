"""The typed scenario: a variant parsed once into frozen objects that carry their source locations."""

from __future__ import annotations

import dataclasses

import pytest

from dsl.scenario import Location, Scenario
from dsl.sweeps import expand
from xhgp.yaml_source import parse_yaml

TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"
TEXT = f"""version: 1
name: recall and a stopped car
scene: {{token: {TOKEN}}}
seed: 7
sweep: {{recall: [0.9, 0.5]}}
edits:
  - op: lane_recall
    recall: ${{recall}}
  - op: insert_agent
    id: stopped_car
    category: vehicle.car
    placement: {{ahead_of: {{agent: focal, distance: 30 m}}}}
checks: {{overlap: warn}}
"""


def _scenarios(text: str = TEXT) -> list[Scenario]:
    return [Scenario.of(v) for v in expand(parse_yaml(text, "s.yaml"))]


def test_a_variant_reads_as_typed_fields_with_their_locations():
    first, second = _scenarios()
    assert first.name == "recall and a stopped car" and first.file == "s.yaml"
    assert first.scene is not None and first.scene.token == TOKEN and first.scene.dataroot is None
    assert first.scene.location == Location("s.yaml", 3, 1)  # where `scene:` stands
    assert first.seed == 7 and first.model_seed == 0  # model_seed not given: the default
    assert [e.op for e in first.edits] == ["lane_recall", "insert_agent"]
    assert [str(e.location) for e in first.edits] == ["s.yaml:7:5", "s.yaml:9:5"]
    assert first.edits[1].path == ("edits", 1) and first.edits[1].id == "stopped_car"
    assert [e.recall for e in (first.edits[0], second.edits[0])] == [0.9, 0.5]  # the sweep's values
    assert first.variant_id != second.variant_id and first.checks["overlap"] == "warn"


def test_a_file_without_seeds_scene_or_edits():
    [bare] = _scenarios("version: 1\n")
    assert bare.scene is None and bare.edits == () and bare.seed == 0 and bare.model_seed == 0
    assert bare.name is None and bare.description == ""


def test_a_scenario_is_read_only():
    [scenario, _] = _scenarios()
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.seed = 1  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.edits[0].recall = 0.1  # type: ignore[misc]
