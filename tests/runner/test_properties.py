"""Properties that hold for any input, checked with hypothesis (derandomised: the same cases every run, on any
machine): the diff of a prediction against a reordering of itself, the bounds of mass moved and route
change, unit conversion, and the aggregates of a study's rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dsl.units import DIMENSIONS, quantity
from runner.diff import diff, identical, summarize
from runner.studies.aggregate import aggregate
from runner.studies.store import ResultRow
from tests import scene_builders as sb
from tests.runner.test_diff import ACCURACY, prediction, straight

PROPERTY = settings(derandomize=True, max_examples=40, deadline=None)

speeds = st.lists(st.floats(0.0, 20.0), min_size=3, max_size=3)
weights = st.lists(st.floats(0.05, 1.0), min_size=3, max_size=3)


def _normalised(w: list[float]) -> np.ndarray:
    p = np.asarray(w, dtype=np.float64)
    return (p / p.sum()).astype(np.float32)


@PROPERTY
@given(speeds, weights, st.permutations([0, 1, 2]))
def test_a_reordered_prediction_moves_no_mass_and_changes_no_speed(v, w, order):
    scene = sb.straight_road()
    modes = np.stack([straight(s, x=float(i)) for i, s in enumerate(v)])  # distinct sideways offsets
    p = _normalised(w)
    factual = prediction(modes, p)
    shuffled = prediction(modes[list(order)], p[list(order)])
    d = diff(
        summarize(scene, factual, ACCURACY),
        summarize(scene, shuffled, ACCURACY),
        identical(factual, shuffled),
    )
    assert d.mass_moved == pytest.approx(0.0, abs=1e-6)
    assert np.abs(d.mean_speed_change).max() == pytest.approx(0.0, abs=1e-4)
    assert sorted((pair.factual, pair.counterfactual) for pair in d.pairs) == [
        (i, list(order).index(i)) for i in range(3)
    ]


@PROPERTY
@given(speeds, weights, speeds, weights)
def test_mass_moved_and_route_change_lie_between_0_and_1(v1, w1, v2, w2):
    scene = sb.straight_road()
    routes = [(("a:0", "b:0"), 600), (("a:0", "c:0"), 400)]
    a = prediction(np.stack([straight(s) for s in v1]), _normalised(w1), routes)
    b = prediction(np.stack([straight(s) for s in v2]), _normalised(w2), [(("a:0", "b:0"), 1000)])
    d = diff(summarize(scene, a, ACCURACY), summarize(scene, b, ACCURACY), identical(a, b))
    assert -1e-6 <= d.mass_moved <= 1.0 + 1e-6
    assert d.route_tv == pytest.approx(0.4)  # 40 % of a's 1000 traversals take a route b's never take


@PROPERTY
@given(st.sampled_from(sorted(DIMENSIONS)), st.floats(-50.0, 50.0, allow_nan=False))
def test_a_quantity_written_in_any_unit_is_its_si_value(dimension, si_value):
    for unit, factor in DIMENSIONS[dimension].items():
        if not unit:
            continue
        written = f"{si_value / factor!r} {unit}"
        assert quantity(written, dimension) == pytest.approx(si_value, rel=1e-9, abs=1e-9)
    assert quantity(si_value, dimension) == si_value  # a plain number is SI already


@PROPERTY
@given(
    st.lists(st.tuples(st.floats(0.1, 10.0), st.floats(0.1, 10.0), st.booleans()), min_size=2, max_size=12)
)
def test_aggregate_changes_are_the_means_over_the_samples_both_have(samples):
    rows = []
    for i, (f, v, ok) in enumerate(samples):
        rows.append(ResultRow(sample=f"s{i:02d}", variant="factual", status="ok", minADE_5=f))
        rows.append(
            ResultRow(sample=f"s{i:02d}", variant="a/x", status="ok", minADE_5=v)
            if ok
            else ResultRow(sample=f"s{i:02d}", variant="a/x", status="failed", error="no")
        )
    both = [(f, v) for f, v, ok in samples if ok]
    _, (stats,) = aggregate(rows, ["a/x"], ("minADE_5",), resamples=200, seed=3)
    assert stats.failed == len(samples) - len(both)
    if not both:
        assert math.isnan(stats.change["minADE_5"].value)
        return
    f, v = np.array(both).T
    assert stats.change["minADE_5"].value == pytest.approx(float(np.mean(v - f)))
    assert stats.factual["minADE_5"].value == pytest.approx(float(np.mean(f)))
    assert stats.relative["minADE_5"].value == pytest.approx(float(np.mean(v) / np.mean(f) - 1.0))
    change = stats.change["minADE_5"]
    if len(both) >= 2 and math.isfinite(change.low):
        assert change.low <= change.value + 1e-9 and change.value - 1e-9 <= change.high
