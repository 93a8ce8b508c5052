"""An expectation's margin: positive where it holds, negative where it fails, in the quantity's units or its
noise floors; the smaller of the threshold's and the noise floor's margins; all / any their parts'."""

from __future__ import annotations

import pytest

from dsl.expectations import Expectation
from runner.results import ExpectationResult, ExpectationStatus
from runner.search.margin import in_noise_units, margin


def _e(comparison, beyond_noise=None, combine=None, parts=()) -> Expectation:
    return Expectation(
        "f.yaml",
        1,
        (),
        "e",
        "mean_speed",
        comparison=comparison,
        beyond_noise=beyond_noise,
        combine=combine,
        parts=parts,
    )


def _r(measured, noise=None, parts=(), status=ExpectationStatus.PASSED) -> ExpectationResult:
    return ExpectationResult(
        name="e",
        where="f.yaml:1",
        status=status,
        description="",
        measured=measured,
        threshold="",
        noise=noise,
        parts=parts,
    )


@pytest.mark.parametrize(
    ("comparison", "measured", "expected"),
    [
        (("below", -0.3), -0.5, 0.2),
        (("below", -0.3), -0.1, -0.2),
        (("at_least", 0.5), 0.0, -0.5),
        (("above", 0.2), 0.5, 0.3),
        (("between", (1.0, 3.0)), 1.5, 0.5),
        (("between", (1.0, 3.0)), 3.5, -0.5),
    ],
)
def test_the_sign_says_whether_the_comparison_holds(comparison, measured, expected):
    assert margin(_e(comparison), _r(measured)) == pytest.approx(expected)


def test_beyond_noise_adds_a_margin_and_the_smaller_counts():
    e = _e(("below", -0.1), beyond_noise=True)
    assert margin(e, _r(-0.5, noise=0.2)) == pytest.approx(0.3)  # |-0.5| - 0.2 beats -0.1 - (-0.5) = 0.4
    assert margin(e, _r(-0.15, noise=0.2)) == pytest.approx(-0.05)  # within the noise: fails
    assert margin(_e(("below", 1.0), beyond_noise=False), _r(0.1, noise=0.2)) == pytest.approx(0.1)


def test_all_takes_the_smallest_part_any_the_largest_and_nothing_measured_is_none():
    parts = (_e(("below", 0.0)), _e(("above", 0.0)))
    results = (_r(-1.0), _r(-2.0))
    assert margin(_e(None, combine="all", parts=parts), _r(None, parts=results)) == pytest.approx(-2.0)
    assert margin(_e(None, combine="any", parts=parts), _r(None, parts=results)) == pytest.approx(1.0)
    assert margin(_e(("below", 0.0)), _r(None, status=ExpectationStatus.ERROR)) is None
    assert margin(_e(("below", 0.0)), _r(float("nan"))) is None


def test_noise_floors_are_the_unit_where_there_is_one():
    assert in_noise_units(-0.4, _r(1.0, noise=0.2)) == (pytest.approx(-2.0), True)
    assert in_noise_units(-0.4, _r(1.0, noise=0.0)) == (-0.4, False)
    assert in_noise_units(None, _r(None)) == (None, False)
