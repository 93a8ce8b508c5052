"""Names are matched in full (no trailing newline slips past a pattern), a built-in predictor named in
another case is refused with the right name, and a sweep's negative-zero deviation is zero."""

from __future__ import annotations

import pytest

from dsl.expectations import parse_expectations
from dsl.sweeps import expand
from dsl.validate import validate
from xhgp.yaml_source import parse_yaml

TOKEN = "ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5"
EXPECT = (
    "expect:\n  - {name: slower, quantity: mean_speed, of: change, at: 6 s, below: 0,"
    " known_failure: why, known_failure_for: [%s]}\n"
)


def _messages(text: str) -> list[str]:
    return [str(p) for p in validate(parse_yaml(text, "s.yaml"))]


@pytest.mark.parametrize(
    "text",
    [
        'version: 1\nname: "x\\n"\nedits: []\n',
        f'version: 1\nscene: {{token: "{TOKEN}\\n"}}\nedits: []\n',
        "version: 1\nedits: []\n" + EXPECT % '"xhgp-town\\n"',
    ],
)
def test_a_trailing_newline_does_not_pass_a_name_pattern(text):
    assert any("badly formed" in m for m in _messages(text)), _messages(text)


def test_a_builtin_predictor_named_in_another_case_is_refused_with_its_name():
    source = parse_yaml("version: 1\nedits: []\n" + EXPECT % "XHGP-TOWN, my-own-model", "s.yaml")
    assert not validate(source)  # the schema cannot know the registry
    _, problems = parse_expectations(source)
    assert [p.suggestion for p in problems] == ["xhgp-town"]
    assert "names match exactly" in problems[0].message and problems[0].path[-1] == 0


def test_a_normal_sweep_with_a_negative_zero_deviation_draws_its_mean():
    text = "version: 1\nsweep: {n: {normal: {mean: 2, std: -0.0}, samples: 2}}\nedits:\n  - {op: lane_recall, recall: '${n}'}\n"
    variants = expand(parse_yaml(text, "s.yaml"))
    assert [v.params["n"] for v in variants] == [2.0, 2.0]
