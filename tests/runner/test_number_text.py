"""The one way reports write numbers and intervals."""

from __future__ import annotations

import math

from runner.number_text import interval_text, number_text, significant_text
from runner.studies.bootstrap import Interval


def test_intervals_numbers_and_what_is_missing():
    i = Interval(0.1234, 0.1, 0.15)
    assert interval_text(i) == "0.123 [0.100, 0.150]"
    assert interval_text(i, 100.0, 1, " %", signed=True) == "+12.3 % [+10.0, +15.0]"
    assert interval_text(Interval(0.5, math.nan, math.nan)) == "0.500"  # one sample: no interval
    assert interval_text(Interval(math.nan, math.nan, math.nan)) == "-"
    assert number_text(1.005, 1) == "1.0" and number_text(-0.25, 2, signed=True) == "-0.25"
    assert number_text(None) == number_text(math.inf) == number_text(math.nan) == "-"
    assert significant_text(1234.5) == "1.23e+03" and significant_text(None) == "-"
