"""Sweeps: one scenario file, many variants. Each variant resolves every `${name}` and has a stable id.

Axes: a list of values; `range: {start, stop, step}` (stop included when it falls on the grid); seeded
random draws `uniform: {low, high}` / `normal: {mean, std}` with `samples`. `sweep_mode: grid` (default)
takes every combination, `zip` the i-th value of each axis together. Random draws come from a generator
seeded by (the file's seed, the axis name), never from global state, so they do not depend on the order or
parallelism of a run. Variants are validated against the schema again after substitution.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import sys
from dataclasses import dataclass

import numpy as np

from dsl.seeds import edit_seed_of
from dsl.validate import validate
from xhgp.problems import Problem, ScenarioError, suggest
from xhgp.seeds import derived_seed
from xhgp.yaml_source import Source

_REF = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


@dataclass(frozen=True)
class Variant:
    """One resolved scenario: `data` has no `${...}` left; `id` hashes the scenario name and parameters."""

    id: str
    label: str
    params: dict
    source: Source  # the resolved document, positions of the original file(s)


MAX_VARIANTS = 2_000  # a file's sweep; studies over whole splits apply files to many samples instead


def _axis_problems(name: str, axis: list | dict, source: Source) -> list[Problem]:
    """What makes an axis impossible to expand (the schema checks types; finiteness is checked on load)."""
    path = ("sweep", name)
    if isinstance(axis, list):
        return []
    if "range" in axis:
        r = axis["range"]
        if r["step"] <= 0:
            return [
                source.problem(
                    (*path, "range", "step"), "the step of a range must be positive", found=str(r["step"])
                )
            ]
        if r["stop"] < r["start"]:
            return [
                source.problem(
                    (*path, "range"),
                    "a range's stop is below its start",
                    found=f"start {r['start']}, stop {r['stop']}",
                )
            ]
        return []
    if "uniform" in axis and axis["uniform"]["low"] > axis["uniform"]["high"]:
        return [
            source.problem(
                (*path, "uniform"),
                "low is above high",
                found=f"low {axis['uniform']['low']}, high {axis['uniform']['high']}",
            )
        ]
    if "uniform" in axis and not math.isfinite(axis["uniform"]["high"] - axis["uniform"]["low"]):
        return [
            source.problem(
                (*path, "uniform"),
                "the interval is too wide to draw from (high - low overflows)",
                found=f"low {axis['uniform']['low']}, high {axis['uniform']['high']}",
                expected=f"high - low below {sys.float_info.max:.3g}",
            )
        ]
    if "normal" in axis and not math.isfinite(abs(axis["normal"]["mean"]) + 40 * axis["normal"]["std"]):
        return [
            source.problem(
                (*path, "normal"),
                "mean and std are too large to draw from (a draw overflows)",
                found=f"mean {axis['normal']['mean']}, std {axis['normal']['std']}",
            )
        ]
    if "normal" in axis and axis["normal"]["std"] < 0:
        return [
            source.problem((*path, "normal", "std"), "std must be >= 0", found=str(axis["normal"]["std"]))
        ]
    return []


def _axis_size(axis: list | dict) -> float:
    if isinstance(axis, list):
        return len(axis)
    if "range" in axis:
        r = axis["range"]
        return float(np.floor((r["stop"] - r["start"]) / r["step"] + 1e-9) + 1)
    return axis["samples"]


def _axis_values(name: str, axis: list | dict, seed: int) -> list:
    if isinstance(axis, list):
        return list(axis)
    if "range" in axis:
        r = axis["range"]
        n = int(np.floor((r["stop"] - r["start"]) / r["step"] + 1e-9)) + 1
        return [round(r["start"] + k * r["step"], 12) for k in range(n)]
    rng = np.random.default_rng(derived_seed("sweep", int(seed), name))
    if "uniform" in axis:
        return [
            float(v) for v in rng.uniform(axis["uniform"]["low"], axis["uniform"]["high"], axis["samples"])
        ]
    std = float(axis["normal"]["std"]) + 0.0  # -0.0 is 0 (numpy refuses a negative zero scale)
    return [float(v) for v in rng.normal(axis["normal"]["mean"], std, axis["samples"])]


def _substitute(
    value: object, params: dict, path: tuple, source: Source, problems: list[Problem], touched: set
):
    if isinstance(value, dict):
        return {k: _substitute(v, params, (*path, k), source, problems, touched) for k, v in value.items()}
    if isinstance(value, list):
        return [_substitute(v, params, (*path, i), source, problems, touched) for i, v in enumerate(value)]
    if not isinstance(value, str) or "${" not in value:
        return value
    touched.add(path[:2] if path[0] in ("edits", "expect") else path[:1])  # the part to validate again
    for name in _REF.findall(value):
        if name not in params:
            problems.append(
                source.problem(
                    path,
                    f"unknown parameter ${{{name}}}",
                    expected="a key of sweep or params",
                    suggestion=suggest(name, params),
                )
            )
    whole = _REF.fullmatch(value)
    if whole and whole.group(1) in params:
        return params[whole.group(1)]  # keeps the parameter's type (a number stays a number)
    return _REF.sub(lambda m: str(params.get(m.group(1), m.group(0))), value)


def _label(params: dict) -> str:
    def fmt(v: object) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return ", ".join(f"{k}={fmt(v)}" for k, v in params.items()) or "base"


def expand(source: Source) -> list[Variant]:
    """Every variant of a (schema-valid, extends-resolved) document, in a fixed order."""
    data = source.data
    seed = edit_seed_of(data)
    defaults = dict(data.get("params", {}))
    sweep = data.get("sweep", {})
    axis_problems = [p for name, axis in sweep.items() for p in _axis_problems(name, axis, source)]
    if axis_problems:
        raise ScenarioError(axis_problems)
    sizes = {name: _axis_size(axis) for name, axis in sweep.items()}
    total = (
        float(np.prod(list(sizes.values()), dtype=float))
        if data.get("sweep_mode", "grid") == "grid"
        else max(sizes.values(), default=1)
    )
    if total > MAX_VARIANTS:
        raise ScenarioError(
            [
                source.problem(
                    ("sweep",),
                    f"the sweep makes {total:.3g} variants",
                    expected=f"at most {MAX_VARIANTS}",
                    found=", ".join(f"{k}: {v:.3g}" for k, v in sizes.items()),
                )
            ]
        )
    axes = {name: _axis_values(name, axis, seed) for name, axis in sweep.items()}
    if data.get("sweep_mode", "grid") == "zip":
        lengths = {name: len(v) for name, v in axes.items()}
        if len(set(lengths.values())) > 1:
            raise ScenarioError(
                [source.problem(("sweep_mode",), "zip needs axes of equal length", found=str(lengths))]
            )
        combos = list(zip(*axes.values(), strict=True)) if axes else [()]
    else:
        combos = list(itertools.product(*axes.values()))
    body = {k: v for k, v in data.items() if k not in ("sweep", "sweep_mode", "search", "params")}
    variants, problems = [], []
    checked: dict[tuple, list[Problem]] = {}
    for combo in combos:
        params = {**defaults, **dict(zip(axes, combo, strict=True))}
        touched: set[tuple] = set()
        resolved = _substitute(body, params, (), source, problems, touched)
        if problems:
            raise ScenarioError(_unique(problems))
        variant_source = Source(source.file, resolved, source.positions)
        # the variants differ only where values were filled in: the same values, the same problems
        filled = tuple(sorted((path, repr(_at(resolved, path))) for path in touched))
        if filled not in checked:
            checked[filled] = validate(variant_source, only=touched) if touched else []
        after = checked[filled]
        if after:
            raise ScenarioError(
                [
                    Problem(
                        p.file,
                        p.line,
                        p.column,
                        p.path,
                        f"{p.message} (variant {_label(params)})",
                        p.expected,
                        p.found,
                        p.suggestion,
                    )
                    for p in after
                ]
            )
        key = json.dumps(
            {"name": data.get("name", source.file), "params": params}, sort_keys=True, default=str
        )
        vid = hashlib.sha256(key.encode()).hexdigest()[:12]
        variants.append(Variant(vid, _label({k: params[k] for k in axes}), params, variant_source))
    return variants


def _at(data: object, path: tuple) -> object:
    """The value at `path` (keys and indices) of a document."""
    for key in path:
        data = data[key]
    return data


def _unique(problems: list[Problem]) -> list[Problem]:
    seen, out = set(), []
    for p in problems:
        if (p.path, p.message) not in seen:
            seen.add((p.path, p.message))
            out.append(p)
    return out
