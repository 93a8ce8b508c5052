"""What an edit works with: the document (for positions), its path, a seeded generator, and problem lists.

`Located` reads values at a path of the document and records located problems (the typed edit ops are
parsed with it, `dsl.edits`); `EditContext` adds what applying an edit to a Scene needs."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from dsl.units import UnitError, quantity
from xhgp.problems import DocumentPath, Problem
from xhgp.seeds import derived_seed
from xhgp.yaml_source import Source


class EditFailed(Exception):
    """Raised inside an edit after its problems are recorded: the edit cannot be applied."""


@dataclass
class Located:
    """Problems located at `path` of `source` or below it (`rel`)."""

    source: Source
    path: DocumentPath  # ("edits", i)
    problems: list[Problem] = field(default_factory=list, kw_only=True)

    def fail(self, rel: DocumentPath, message: str, **kwargs) -> EditFailed:
        self.problems.append(self.source.problem((*self.path, *rel), message, **kwargs))
        return EditFailed(message)

    def grid_time(self, spec: Mapping, key: str, rel: DocumentPath = ()) -> float:
        """A time that must lie on the 2 Hz grid (a multiple of 0.5 s)."""
        t = self.quantity(spec, key, "time", rel=rel)
        if abs(t * 2 - round(t * 2)) > 1e-6:
            raise self.fail(
                (*rel, key),
                "times lie on the 2 Hz grid",
                expected="a multiple of 0.5 s",
                found=f"{t:g} s",
                suggestion=f"{round(t * 2) / 2:g} s",
            )
        return t

    def quantity(
        self, spec: Mapping, key: str, dimension: str, default: float | None = None, rel: DocumentPath = ()
    ) -> float:
        """spec[key] in SI units of `dimension` (metres, seconds, radians, m/s, a fraction)."""
        if key not in spec:
            if default is None:
                raise self.fail((*rel, key), f"missing {key}")
            return default
        try:
            return quantity(spec[key], dimension)
        except UnitError as exc:
            raise self.fail((*rel, key), str(exc), expected=exc.expected, found=repr(spec[key])) from None


@dataclass
class EditContext(Located):
    seed: int
    variant_id: str
    moved: dict[str, int] = field(
        default_factory=dict
    )  # agent -> the last edit that placed or moved it (shared)
    sample: str = ""  # the prediction token the edits act on (a study applies one file to many samples)

    def mark_moved(self, agent_id: str) -> None:
        """Record that this edit placed or moved the agent (plausibility checks then point at this edit)."""
        self.moved[agent_id] = int(self.path[-1])

    def rng(self) -> np.random.Generator:
        """A generator seeded from (scenario seed, variant, sample, edit index): independent of run order, and
        of the other samples of a study."""
        return np.random.default_rng(
            derived_seed("edit", int(self.seed), self.variant_id, self.sample, int(self.path[-1]))
        )
