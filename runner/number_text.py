"""How every report writes a number and an interval: one place, so a table of a study, a comparison of
predictors, a faithfulness table and a search report agree. A value that is missing or not finite is "-";
an interval's bounds are left out where they are not finite (one sample has no interval)."""

from __future__ import annotations

import math
from typing import Protocol


class _Interval(Protocol):
    value: float
    low: float
    high: float


def _finite(x: float | None) -> bool:
    return x is not None and math.isfinite(x)


def number_text(x: float | None, digits: int = 2, signed: bool = False) -> str:
    """`x` with `digits` decimals (a sign always with `signed`), "-" when missing or not finite."""
    if not _finite(x):
        return "-"
    return f"{x:+.{digits}f}" if signed else f"{x:.{digits}f}"


def significant_text(x: float | None, digits: int = 3) -> str:
    """`x` to `digits` significant digits, "-" when missing or not finite."""
    return f"{x:.{digits}g}" if _finite(x) else "-"


def interval_text(
    x: _Interval, scale: float = 1.0, digits: int = 3, unit: str = "", signed: bool = False
) -> str:
    """ "value[unit] [low, high]" of an interval, each times `scale`; "-" when the value is not finite."""
    if not _finite(x.value):
        return "-"
    sign = "+" if signed else ""
    bounds = (
        f" [{x.low * scale:{sign}.{digits}f}, {x.high * scale:{sign}.{digits}f}]"
        if _finite(x.low) and _finite(x.high)
        else ""
    )
    return f"{x.value * scale:{sign}.{digits}f}{unit}{bounds}"
