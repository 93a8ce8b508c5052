"""A validated, resolved scenario as frozen objects, parsed once: what every later stage (the compiler, the
runner, studies) reads instead of the YAML mapping.

`Scenario.of(variant)` reads one variant of a file (its sweep parameters substituted): the base scene it
names, its two seeds, its edits in the file's order as typed ops (`dsl.edits`, one class per `op`,
quantities in SI units), each with its source location, and its plausibility check settings. An edit that
does not parse (a length given in seconds, a recall of 1.5) is left out and its located problem kept in
`problems`, so the compiler reports it with the problems of the other edits.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from dsl.edit_ops import Edit
from dsl.edits import parse_edits
from dsl.location import Location
from dsl.seeds import edit_seed_of, model_seed_of
from dsl.sweeps import Variant
from xhgp.problems import Problem
from xhgp.yaml_source import Source


@dataclass(frozen=True)
class SceneRef:
    """The factual sample a scenario edits: a prediction token (`INSTANCE_SAMPLE`), and the dataset it is in
    (None: the shipped demo town; a relative dataroot is relative to the file)."""

    token: str
    dataroot: str | None
    version: str | None
    location: Location


@dataclass(frozen=True)
class Scenario:
    """One variant of a scenario file, typed. seed: every random draw of its edits and sweeps; model_seed:
    the run seed of the model's sampling (both 0 when the file does not say, `dsl.seeds`)."""

    variant_id: str
    label: str
    name: str | None  # the file's `name` (reports fall back to the file's stem)
    description: str
    scene: SceneRef | None  # None: the file names no scene (a study applies it to every sample it chooses)
    seed: int
    model_seed: int
    edits: tuple[Edit, ...]  # those that parse, in file order
    checks: Mapping[str, object]
    source: Source
    problems: tuple[Problem, ...] = ()  # of the edits that do not parse

    @property
    def file(self) -> str:
        """The scenario file's path, as given."""
        return self.source.file

    @classmethod
    def of(cls, variant: Variant) -> Scenario:
        """The typed scenario of one expanded variant (its edits parsed, their problems kept)."""
        source = variant.source
        data = source.data
        scene = data.get("scene") or None
        edits, problems = parse_edits(source, data.get("edits", []))
        return cls(
            variant_id=variant.id,
            label=variant.label,
            name=None if data.get("name") is None else str(data["name"]),
            description=str(data.get("description", "")),
            scene=None
            if scene is None
            else SceneRef(
                token=str(scene.get("token", "")),
                dataroot=scene.get("dataroot"),
                version=scene.get("version"),
                location=Location.of(source, ("scene",)),
            ),
            seed=edit_seed_of(data),
            model_seed=model_seed_of(data),
            edits=edits,
            checks=MappingProxyType(data.get("checks", {})),
            source=source,
            problems=problems,
        )
