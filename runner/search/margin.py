"""How far an expectation's measured value lies from its threshold: positive where it holds, negative where
it fails, zero on the threshold; in the quantity's units, and in units of its noise floor.

below / at_most: threshold - measured; above / at_least: measured - threshold; between: the distance to the
nearer end (negative outside). `beyond_noise: true` adds |measured| - noise, `false` noise - |measured|, and
the smaller of the two margins counts (both must hold). `all`: the smallest part's, `any`: the largest.
"""

from __future__ import annotations

import math

from dsl.expectations import Expectation
from runner.results import ExpectationResult, ExpectationStatus

NOISE_FLOOR_MIN = 1e-6  # below this a noise floor is no unit: the margin stays in the quantity's units


def margin(expectation: Expectation, result: ExpectationResult) -> float | None:
    """The signed margin in the quantity's units; None where nothing was measured (an error, not available)."""
    if expectation.combine:
        parts = [margin(e, r) for e, r in zip(expectation.parts, result.parts, strict=False)]
        if not parts or any(p is None for p in parts):
            return None
        return min(parts) if expectation.combine == "all" else max(parts)
    if result.measured is None or result.status in (ExpectationStatus.ERROR, ExpectationStatus.NOT_AVAILABLE):
        return None
    value = float(result.measured)
    if not math.isfinite(value):
        return None
    margins = []
    if expectation.comparison is None:  # identical_to_factual: 1 when it holds, 0 when it does not
        margins.append(value - 0.5)
    else:
        name, threshold = expectation.comparison
        if name in ("below", "at_most"):
            margins.append(float(threshold) - value)
        elif name in ("above", "at_least"):
            margins.append(value - float(threshold))
        else:
            low, high = threshold
            margins.append(min(value - float(low), float(high) - value))
    if expectation.beyond_noise is not None and result.noise is not None:
        beyond = abs(value) - float(result.noise)
        margins.append(beyond if expectation.beyond_noise else -beyond)
    return min(margins)


def in_noise_units(value: float | None, result: ExpectationResult) -> tuple[float | None, bool]:
    """(A margin divided by the result's noise floor, True) where it has one; else (the margin, False)."""
    noise = float(result.noise) if result.noise is not None else 0.0
    if value is None or noise <= NOISE_FLOOR_MIN:
        return value, False
    return value / noise, True
