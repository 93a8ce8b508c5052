"""The study's bootstrap intervals: scipy's paired BCa (and its percentile fall-back), computed with the
jackknife's leave-one-out means written out; the bounds equal `scipy.stats.bootstrap`'s to rounding, on
skewed, constant, tiny and heavy-tailed data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from runner.studies.bootstrap import (
    Interval,
    _scipy_interval,
    bootstrap_interval,
    mean_change,
    relative_change,
)


def _cases():
    rng = np.random.default_rng(4)
    n = 300
    f = rng.gamma(2.0, 1.0, n)
    yield "skewed", (f, f * rng.lognormal(0.1, 0.4, n))
    yield "heavy tails", (np.abs(rng.standard_cauchy(n)) + 1.0, np.abs(rng.standard_cauchy(n)) + 1.0)
    yield "few distinct values", (np.repeat([1.0, 2.0], n // 2), np.repeat([1.0, 3.0], n // 2))
    yield "three samples", (np.array([1.0, 2.0, 4.0]), np.array([1.5, 2.0, 3.0]))
    yield "constant change", (f, f + 0.5)


@pytest.mark.parametrize("name, data", list(_cases()))
@pytest.mark.parametrize("statistic", [np.mean, mean_change, relative_change])
def test_the_intervals_are_scipys(name, data, statistic):
    data = data[:1] if statistic is np.mean else data
    point = float(statistic(*data, axis=-1))
    mine = bootstrap_interval(data, statistic, 0.95, 500, seed=11)
    scipys = _scipy_interval(data, statistic, point, 0.95, 500, 11)
    assert mine.value == scipys.value
    for a, b in ((mine.low, scipys.low), (mine.high, scipys.high)):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), (name, mine, scipys)


def test_what_has_no_interval():
    assert math.isnan(bootstrap_interval((np.array([1.0]),), np.mean, 0.95, 200, 0).low)
    same = bootstrap_interval((np.full(20, 2.0),), np.mean, 0.95, 200, 0)
    assert same == Interval(2.0, 2.0, 2.0)  # every resample alike
