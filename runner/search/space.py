"""The search space of a scenario file: its `search:` block's and its sweep's axes, each with bounds.

`range: {start, stop, step}` is a grid of its own (a stepped number), `uniform: {low, high}` a continuous
interval, `normal: {mean, std}` the interval mean +- 3 std, and a list of values a choice among them. A file
without a sweep, or an axis whose bounds are empty, is one located error.
"""

from __future__ import annotations

from dataclasses import dataclass

from xhgp.problems import ScenarioError
from xhgp.yaml_source import Source

NORMAL_SPAN_STD = 3.0  # a normal axis is searched over mean +- 3 std


@dataclass(frozen=True)
class Axis:
    """One searched parameter: kind "float" (low..high, step None or the range's step) or "choice"."""

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    step: float | None = None
    choices: tuple = ()

    def grid(self, points: int) -> list:
        """`points` values spread over the axis (its own grid for a range or a choice)."""
        if self.kind == "choice":
            return list(self.choices)
        if self.step is not None:
            n = int((self.high - self.low) / self.step + 1e-9) + 1
            return [round(self.low + k * self.step, 12) for k in range(n)]
        if points == 1:
            return [0.5 * (self.low + self.high)]
        return [self.low + (self.high - self.low) * k / (points - 1) for k in range(points)]

    def middle(self) -> object:
        """Where the axis is held while another is searched: the middle of its bounds, or its first choice."""
        if self.kind == "choice":
            return self.choices[0]
        values = self.grid(3)
        return values[len(values) // 2] if self.step is not None else 0.5 * (self.low + self.high)


def search_space(source: Source) -> list[Axis]:
    """The axes of a (schema-valid) scenario document: its `search:` block's, then its sweep's (a name in
    both is searched over the search block's bounds), in file order."""
    block = source.data.get("search") or {}
    sweep = {**{k: v for k, v in (source.data.get("sweep") or {}).items() if k not in block}, **block}
    if not sweep:
        raise ScenarioError(
            [
                source.problem(
                    ("sweep",) if "sweep" in source.data else (),
                    "nothing to search: the file has no sweep parameter and no search block",
                    hint="give the searched parameters a range or a distribution under `search:` (or `sweep:`) "
                    "(e.g. `distance: {uniform: {low: 8, high: 60}, samples: 1}`) and refer to them as ${name}",
                )
            ]
        )
    axes, problems = [], []
    for name, axis in sweep.items():
        where = ("search" if name in block else "sweep", name)
        if isinstance(axis, list):
            axes.append(Axis(name, "choice", choices=tuple(axis)))
            continue
        if "range" in axis:
            r = axis["range"]
            low, high, step = float(r["start"]), float(r["stop"]), float(r["step"])
        elif "uniform" in axis:
            low, high, step = float(axis["uniform"]["low"]), float(axis["uniform"]["high"]), None
        else:
            mean, std = float(axis["normal"]["mean"]), float(axis["normal"]["std"])
            low, high, step = mean - NORMAL_SPAN_STD * std, mean + NORMAL_SPAN_STD * std, None
        if not high > low:
            problems.append(
                source.problem(where, "an empty interval to search", found=f"{low:g} to {high:g}")
            )
            continue
        axes.append(Axis(name, "float", low, high, step))
    if problems:
        raise ScenarioError(problems)
    return axes
