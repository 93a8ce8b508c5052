"""JSON holds no NaN or infinity: `finite_only` turns each into null and says where it was and what it held,
so a report stays valid JSON (Python's `json` would write the non-standard `NaN` / `Infinity`)."""

from __future__ import annotations

import json
import math


def finite_only(value: object, path: str = "") -> tuple[object, dict[str, str]]:
    """(`value` with every non-finite float replaced by None, {JSON path: "nan" | "inf" | "-inf"})."""
    found: dict[str, str] = {}

    def walk(v: object, where: str) -> object:
        if isinstance(v, float) and not math.isfinite(v):
            found[where or "."] = "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
            return None
        if isinstance(v, dict):
            return {k: walk(x, f"{where}.{k}" if where else str(k)) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [walk(x, f"{where}[{i}]") for i, x in enumerate(v)]
        return v

    return walk(value, path), found


def with_reasons(document: dict) -> dict:
    """`document` with non-finite numbers as null and, when there were any, a `non_finite` key saying where
    each was and what it held (a value JSON cannot hold: written as null)."""
    clean, found = finite_only(document)
    if found:
        clean["non_finite"] = found
    return clean


def strict_dumps(value: object, **kwargs) -> str:
    """`json.dumps` that refuses NaN and infinity (call `finite_only` / `with_reasons` first)."""
    return json.dumps(value, allow_nan=False, **kwargs)
