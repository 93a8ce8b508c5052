"""Expectations: parsed with located errors, and evaluated - passing, failing, known failures, any / all."""

from __future__ import annotations

import numpy as np
import pytest

from dsl.expectations import parse_expectations
from dsl.sweeps import expand
from dsl.validate import validate
from runner.diff import diff, identical, summarize
from runner.single.expect import Evaluation, Side, evaluate
from tests import scene_builders as sb
from tests.runner.test_diff import ACCURACY, prediction, straight
from xhgp.problems import ScenarioError
from xhgp.yaml_source import parse_yaml

HEADER = "version: 1\nname: e\nscene: {token: aa_bb}\n"


def expectations(text: str):
    source = parse_yaml(HEADER + text, "e.yaml")
    problems = validate(source, allow_refs=True)
    if problems:
        return None, problems
    variant = expand(source)[0]
    return parse_expectations(variant.source)


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        (
            "expect:\n  - {quantity: mean_speed, at: 7 s, below: 3 m/s}\n",
            5,
            "time outside the predicted horizon",
        ),
        ("expect:\n  - {quantity: mean_speed, at: 1.2 s, below: 3 m/s}\n", 5, "2 Hz grid"),
        ("expect:\n  - {quantity: mean_speed, below: 3 m/s}\n", 5, "mean_speed needs 'at'"),
        ("expect:\n  - {quantity: mean_speed, at: 3 s, below: 3 m}\n", 5, "is a length, not a speed"),
        ("expect:\n  - {quantity: mean_speed, at: 3 s}\n", 5, "give exactly one comparison"),
        ("expect:\n  - {quantity: min_ade, k: 3, below: 1 m}\n", 5, "reported for k in [5, 10]"),
        ("expect:\n  - {quantity: mass_moved, of: change, below: 10 %}\n", 5, "'of' does not apply"),
        (
            "expect:\n  - {quantity: mean_speed, at: 3 s, above: 1, beyond_noise: true}\n",
            5,
            "applies to a change",
        ),
        ("expect:\n  - {quantity: speed, at: 3 s, below: 1}\n", 5, "value not allowed"),
        (
            "expect:\n  - {quantity: route_change, between: [50 %, 10 %]}\n",
            5,
            "low end is above the high end",
        ),
    ],
)
def test_bad_expectations_are_located_errors(text, line, message):
    parsed, problems = expectations(text)
    assert problems, parsed
    assert any(message in str(p) and p.line == line for p in problems), [str(p) for p in problems]


def test_expectations_parse_units_and_sweep_values():
    parsed, problems = expectations(
        "sweep: {t: [2, 6]}\nexpect:\n"
        "  - {quantity: mean_speed, at: '${t} s', of: relative_change, below: -30 %, beyond_noise: true}\n"
        "  - {any: [{quantity: mean_speed, at: 6 s, below: 10 km/h}, {quantity: route_change, above: 0.2}]}\n"
    )
    assert problems == []
    speed, combined = parsed
    assert speed.args["at"] == 2.0 and speed.comparison == ("below", -0.3) and speed.line == 6
    assert combined.combine == "any" and combined.parts[0].comparison == ("below", pytest.approx(10 / 3.6))


def _evaluation(cf_speed: float, noise_speed: float = 10.0) -> Evaluation:
    scene = sb.straight_road()
    f_pred = prediction([straight(10), straight(10)], [0.5, 0.5])
    c_pred = prediction([straight(cf_speed), straight(cf_speed)], [0.5, 0.5])
    n_pred = prediction([straight(noise_speed), straight(10)], [0.5, 0.5])
    f, c, n = (summarize(scene, p, ACCURACY) for p in (f_pred, c_pred, n_pred))
    source = parse_yaml(HEADER, "e.yaml")
    return Evaluation(
        source,
        "v",
        Side(f, scene),
        Side(c, scene),
        diff(f, c, identical(f_pred, c_pred)),
        ((Side(n, scene), diff(f, n, identical(f_pred, n_pred))),),
    )


def _one(text: str):
    parsed, problems = expectations("expect:\n  - " + text + "\n")
    assert problems == []
    return parsed[0]


def test_expectations_pass_and_fail_with_the_measured_value_and_location():
    ev = _evaluation(cf_speed=5.0, noise_speed=9.0)
    slower = evaluate(
        _one("{quantity: mean_speed, at: 6 s, of: relative_change, below: -30 %, beyond_noise: true}"), ev
    )
    assert slower.status == "passed" and slower.measured == pytest.approx(-0.5) and slower.where == "e.yaml:5"
    assert slower.noise == pytest.approx(0.05)  # the noise seed's mode at 9 m/s: (9.5 - 10) / 10
    faster = evaluate(_one("{quantity: mean_speed, at: 6 s, of: change, above: 0 m/s}"), ev)
    assert faster.status == "failed" and faster.measured == pytest.approx(-5.0)
    assert evaluate(_one("{quantity: identical_to_factual}"), ev).status == "failed"
    assert (
        evaluate(_one("{quantity: manoeuvre_probability, manoeuvre: straight, at_least: 100 %}"), ev).status
        == "passed"
    )


def test_within_noise_is_not_beyond_it():
    ev = _evaluation(cf_speed=9.8, noise_speed=9.0)  # a change of -1 %, sampling alone gives -5 %
    e = evaluate(
        _one("{quantity: mean_speed, at: 6 s, of: relative_change, below: 0 %, beyond_noise: true}"), ev
    )
    assert e.status == "failed" and e.measured < 0 and abs(e.measured) < e.noise


def test_known_failures_and_combinations():
    ev = _evaluation(cf_speed=5.0)
    known = evaluate(
        _one("{quantity: mean_speed, at: 6 s, above: 8 m/s, known_failure: the model brakes}"), ev
    )
    assert (
        known.status == "known failure"
        and not known.counts_as_failure
        and known.message == "the model brakes"
    )
    lucky = evaluate(
        _one("{quantity: mean_speed, at: 6 s, below: 8 m/s, known_failure: expected to fail}"), ev
    )
    assert lucky.status == "unexpectedly passed"
    any_ = evaluate(
        _one("{any: [{quantity: mean_speed, at: 6 s, above: 8 m/s}, {quantity: mass_moved, at_most: 0}]}"), ev
    )
    all_ = evaluate(
        _one("{all: [{quantity: mean_speed, at: 6 s, above: 8 m/s}, {quantity: mass_moved, at_most: 0}]}"), ev
    )
    assert any_.status == "passed" and all_.status == "failed" and len(all_.parts) == 2


def test_a_known_failure_for_some_predictors_holds_for_them_only():
    from dataclasses import replace

    ev = _evaluation(cf_speed=5.0)
    e = _one(
        "{quantity: mean_speed, at: 6 s, above: 8 m/s, known_failure: it brakes, known_failure_for: [slow]}"
    )
    assert e.known_failure_for == ("slow",)
    assert evaluate(e, replace(ev, predictor="slow")).status == "known failure"
    assert evaluate(e, replace(ev, predictor="other")).status == "failed"
    _, problems = expectations("expect:\n  - {quantity: mass_moved, at_most: 1, known_failure_for: [a]}\n")
    assert problems and "known_failure" in str(problems[0])


def test_what_a_predictor_cannot_give_is_not_available_neither_passed_nor_failed():
    from dataclasses import replace

    from xhgp.inference import Capability

    ev = replace(_evaluation(cf_speed=5.0), predictor="physics-cv", capabilities=frozenset())
    route = evaluate(_one("{quantity: route_change, at_most: 100 %}"), ev)
    assert route.status == "not available" and not route.counts_as_failure
    assert "needs traversals" in route.message and "physics-cv" in route.message

    def combined(kind: str, other: str):
        return evaluate(
            _one(f"{{{kind}: [{{quantity: route_change, at_most: 1}}, {{quantity: {other}}}]}}"), ev
        )

    assert combined("any", "mass_moved, at_most: 1").status == "passed"  # one available part passes
    assert combined("any", "mass_moved, above: 1").status == "not available"  # undecided without the route
    assert combined("all", "mass_moved, above: 1").status == "failed"  # one available part fails
    assert combined("all", "mass_moved, at_most: 1").status == "not available"
    assert evaluate(_one("{quantity: mean_speed, at: 6 s, below: 8 m/s}"), ev).status == "passed"
    full = replace(ev, capabilities=frozenset(Capability))
    assert evaluate(_one("{quantity: route_change, at_most: 100 %}"), full).status == "passed"


def test_a_missing_lane_or_agent_is_an_error_result_not_a_crash():
    ev = _evaluation(cf_speed=5.0)
    e = evaluate(_one("{quantity: route_probability, lanes: {tokens: [nosuchlane]}, above: 0}"), ev)
    assert e.status == "error" and "matches 0 lanes" in e.message
    e = evaluate(_one("{quantity: clearance, agents: {token: ghost}, at_least: 1 m}"), ev)
    assert e.status == "error" and "ghost" in e.message


def test_a_bad_expectation_stops_cf_check(tmp_path, demo_cache):
    from dsl.compiler import SceneProvider, compile_file

    path = tmp_path / "bad.yaml"
    path.write_text(
        "version: 1\nname: bad\nscene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}\n"
        "expect:\n  - quantity: mean_speed\n    at: 9 s\n    below: 1 m/s\n"
    )
    with pytest.raises(ScenarioError) as exc:
        compile_file(path, SceneProvider())
    assert "bad.yaml:6:5: error: expect[0].at: time outside the predicted horizon" in str(exc.value)


def test_zero_factual_value_makes_relative_change_an_error():
    ev = _evaluation(cf_speed=5.0)
    e = evaluate(
        _one("{quantity: manoeuvre_probability, manoeuvre: stop, of: relative_change, above: 0}"), ev
    )
    assert e.status == "error" and "undefined" in e.message
    assert np.isfinite(
        evaluate(
            _one("{quantity: manoeuvre_probability, manoeuvre: stop, of: change, above: -1}"), ev
        ).measured
    )
