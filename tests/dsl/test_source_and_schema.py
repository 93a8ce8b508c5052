"""Reading scenario files: safe YAML with positions, schema validation with located, helpful problems."""

from __future__ import annotations

import math
import os
from pathlib import Path

import jsonschema
import pytest

from dsl.units import UnitError, quantity
from dsl.validate import schema, validate
from xhgp.problems import ScenarioError
from xhgp.yaml_source import MAX_BYTES, load_source, parse_yaml


def _problems(text: str):
    return validate(parse_yaml(text, "s.yaml"))


def test_the_schema_is_a_valid_draft_2020_12_schema():
    jsonschema.Draft202012Validator.check_schema(schema())
    assert schema()["$schema"].endswith("2020-12/schema")


def test_positions_point_at_keys_and_items():
    src = parse_yaml("version: 1\nedits:\n  - op: lane_recall\n    recall: 80 %\n", "s.yaml")
    assert src.where(("edits", 0, "recall")) == ("s.yaml", 4, 5)
    assert src.where(("edits", 0)) == ("s.yaml", 3, 5)
    assert src.where(("edits", 0, "nowhere", 3)) == ("s.yaml", 3, 5)  # nearest located ancestor


def test_unsafe_yaml_tags_are_refused():
    with pytest.raises(ScenarioError):
        parse_yaml("version: !!python/object/apply:os.system ['true']\n")


def test_syntax_error_and_duplicate_keys_are_located():
    with pytest.raises(ScenarioError) as exc:
        parse_yaml("version: 1\nedits: [\n", "bad.yaml")
    assert "bad.yaml:" in str(exc.value) and "not valid YAML" in str(exc.value)
    with pytest.raises(ScenarioError) as exc:
        parse_yaml("version: 1\nseed: 1\nseed: 2\n", "dup.yaml")
    assert "dup.yaml:3:1" in str(exc.value) and "duplicate key 'seed'" in str(exc.value)


def test_missing_file_is_one_clear_problem(tmp_path):
    with pytest.raises(ScenarioError, match="file not found"):
        load_source(tmp_path / "absent.yaml")


@pytest.mark.parametrize("kind", ["a character device", "a FIFO", "a folder"])
def test_what_is_not_a_regular_file_is_refused_before_it_is_read(tmp_path, kind):
    if kind == "a character device":
        path = Path("/dev/zero")  # endless: reading it whole took all memory
    elif kind == "a FIFO":
        path = tmp_path / "pipe.yaml"
        os.mkfifo(path)  # opening it for reading blocked forever
    else:
        path = tmp_path
    with pytest.raises(ScenarioError, match=f"not a regular file \\({kind}\\)"):
        load_source(path)


def test_a_file_larger_than_the_limit_is_refused_without_reading_it_all(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_bytes(b"a: 1\n" * (MAX_BYTES + 1))
    with pytest.raises(ScenarioError, match="has more than"):
        load_source(path)


def test_a_byte_that_is_not_utf8_is_located_at_its_line_and_column(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"version: 1\nname: x\ndescription: caf\xe9\n")
    with pytest.raises(ScenarioError) as exc:
        load_source(path)
    (problem,) = exc.value.problems
    assert (problem.line, problem.column) == (3, 17) and "0xe9 is not UTF-8" in problem.message


def test_a_problem_outside_the_sweep_is_not_compiled_two_thousand_times(demo_cache, monkeypatch):
    import dsl.compiler
    from tests.dsl.fuzzing import CORPUS

    calls = []
    original = dsl.compiler.compile_variant
    monkeypatch.setattr(dsl.compiler, "compile_variant", lambda v, p: (calls.append(v.id), original(v, p))[1])
    with pytest.raises(ScenarioError) as exc:
        dsl.compiler.compile_file(
            CORPUS / "034-the-same-error-in-2000-variants.yaml", dsl.compiler.SceneProvider()
        )
    assert len(calls) == 2  # the first failing variant, and the second that only repeats it
    assert "no agent 'nobody'" in str(exc.value) and "1998 more variant(s) not compiled" in str(exc.value)


def test_every_problem_is_reported_at_once_with_suggestions():
    problems = _problems(
        "version: 1\nsed: 3\nedits:\n  - op: remove_agent\n    agents: {}\n"
        "  - op: drop_lanes\n    on_focal_path: {frist: 2}\n"
    )
    text = [str(p) for p in problems]
    assert any("s.yaml:2:1" in t and "did you mean seed?" in t for t in text)
    assert any("edits[0].op" in t and "did you mean remove_agents?" in t for t in text)
    assert any("edits[1].on_focal_path.frist" in t and "did you mean first?" in t for t in text)


def test_placement_needs_exactly_one_anchor():
    problems = _problems(
        "version: 1\nedits:\n  - op: insert_agent\n    category: vehicle.car\n"
        "    placement: {at: {x: 1, y: 2}, ahead_of: {agent: focal, distance: 5 m}}\n"
    )
    assert [p.message for p in problems] == [
        "give exactly one of at, ahead_of, behind, on_path_of, on_crosswalk"
    ]
    assert problems[0].found == "at, ahead_of"


def test_a_valid_file_has_no_problems():
    assert (
        _problems(
            "version: 1\nscene: {token: ab_cd}\nseed: 3\nedits:\n  - op: lane_recall\n    recall: 80 %\n"
        )
        == []
    )


@pytest.mark.parametrize(
    ("value", "dimension", "si"),
    [
        ("10 m", "length", 10.0),
        (3, "length", 3.0),
        ("15 km/h", "speed", 15 / 3.6),
        ("30 deg", "angle", math.pi / 6),
        ("1.5 s", "time", 1.5),
        ("80 %", "fraction", 0.8),
        ("0.8", "fraction", 0.8),
        ("-2.5e1 cm", "length", -0.25),
    ],
)
def test_units_normalise_to_si(value, dimension, si):
    assert quantity(value, dimension) == pytest.approx(si)


@pytest.mark.parametrize(
    ("value", "dimension", "message"),
    [
        ("10 s", "length", "is a time, not a length"),
        ("10 parsecs", "length", "unknown unit"),
        ("10", "length", "needs a unit"),
        (True, "speed", "not a speed"),
        (float("nan"), "time", "finite"),
    ],
)
def test_bad_units_say_what_is_wrong(value, dimension, message):
    with pytest.raises(UnitError, match=message) as exc:
        quantity(value, dimension)
    assert "SI" in exc.value.expected


def _schema_keys(node, out):
    if isinstance(node, dict):
        for key, value in node.get("properties", {}).items():
            out.add(key)
            _schema_keys(value, out)
        for value in node.values():
            _schema_keys(value, out)
    elif isinstance(node, list):
        for value in node:
            _schema_keys(value, out)
    return out


def test_docs_describe_every_key_of_the_schema():
    from pathlib import Path

    docs = (Path(__file__).resolve().parents[2] / "docs" / "dsl.md").read_text()
    missing = sorted(k for k in _schema_keys(schema(), set()) if f"`{k}" not in docs and f"{k}:" not in docs)
    assert missing == []
