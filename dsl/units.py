"""Quantities with units: plain SI numbers, or strings such as `10 m`, `15 km/h`, `30 deg`, `1.5 s`, `80 %`.

Every quantity is normalised to SI (metres, seconds, radians, m/s, m/s^2, a fraction for percentages).
"""

from __future__ import annotations

import math
import re

DIMENSIONS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 0.01, "km": 1000.0},
    "time": {"s": 1.0, "ms": 0.001},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "speed": {"m/s": 1.0, "km/h": 1.0 / 3.6, "kph": 1.0 / 3.6, "mph": 0.44704},
    "acceleration": {"m/s^2": 1.0, "m/s2": 1.0, "g": 9.80665},
    "fraction": {"%": 0.01, "": 1.0},
}
_NUMBER_WITH_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Z/%^0-9]*)\s*$")


LIMITS = {  # the largest magnitude (SI) a scenario may write for each dimension
    "length": 100_000.0,  # 100 km: far beyond any scene
    "time": 3600.0,
    "angle": 100.0,  # radians (about 16 turns)
    "speed": 200.0,
    "acceleration": 100.0,
    "fraction": 1000.0,
}


class UnitError(ValueError):
    """A quantity that cannot be read; the message says what was expected."""

    def __init__(self, message: str, expected: str) -> None:
        super().__init__(message)
        self.expected = expected


def expected_units(dimension: str) -> str:
    units = [u for u in DIMENSIONS[dimension] if u]
    return f"a number in SI units or a string like '3 {units[0]}' (units: {', '.join(units)})"


def quantity(value: object, dimension: str) -> float:
    """`value` in SI units of `dimension` (length, time, angle, speed, acceleration, fraction); finite and
    within `LIMITS` (a 1e308 km shift or an infinite time is an error, not a number)."""
    out = _si(value, dimension)
    if not math.isfinite(out) or abs(out) > LIMITS[dimension]:
        raise UnitError(
            f"{value!r} is out of range ({dimension})", f"at most {LIMITS[dimension]:g} in SI units"
        )
    return out


def _si(value: object, dimension: str) -> float:
    if isinstance(value, bool):
        raise UnitError(f"{value!r} is not a {dimension}", expected_units(dimension))
    if isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:
            raise UnitError(f"{value!r} is out of range", expected_units(dimension)) from None
        if not math.isfinite(number):
            raise UnitError(f"{value!r} is not a finite {dimension}", expected_units(dimension))
        return number
    if isinstance(value, str):
        m = _NUMBER_WITH_UNIT.match(value[:64])
        if m and len(value) <= 64:
            number, unit = float(m.group(1)), m.group(2)
            scale = DIMENSIONS[dimension].get(unit)
            if scale is not None and (unit or dimension == "fraction"):
                return number * scale
            for other, units in DIMENSIONS.items():
                if unit and unit in units and other != dimension:
                    raise UnitError(f"{value!r} is a {other}, not a {dimension}", expected_units(dimension))
            raise UnitError(
                f"unknown unit {unit!r} in {value!r}" if unit else f"{value!r} needs a unit",
                expected_units(dimension),
            )
    raise UnitError(f"{value!r} is not a {dimension}", expected_units(dimension))
