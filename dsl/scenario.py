"""A validated, resolved scenario as frozen objects, parsed once: what every later stage (the compiler, the
runner, studies) reads instead of the YAML mapping.

`Scenario.of(variant)` reads one variant of a file (its sweep parameters substituted): the base scene it
names, its two seeds, its edits in the file's order, each with its source location, and its plausibility
check settings. The edits' arguments stay the validated mappings the edit functions of `dsl.edits` read
(read-only here); their positions come from the `Source`, so an edit's problem still names the file, line
and column of the value at fault.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from dsl.seeds import edit_seed_of, model_seed_of
from dsl.source import Path_, Source
from dsl.sweeps import Variant


@dataclass(frozen=True)
class Location:
    """Where a value stands in its file (1-based line and column; 0 where the value has no position)."""

    file: str
    line: int
    column: int

    @classmethod
    def of(cls, source: Source, path: Path_) -> Location:
        return cls(*source.where(path))

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True)
class SceneRef:
    """The factual sample a scenario edits: a prediction token (`INSTANCE_SAMPLE`), and the dataset it is in
    (None: the shipped demo town; a relative dataroot is relative to the file)."""

    token: str
    dataroot: str | None
    version: str | None
    location: Location


@dataclass(frozen=True)
class EditSpec:
    """One entry of `edits:`: its index in the list, its operation and its validated arguments (read-only;
    `args["op"]` is `op`)."""

    index: int
    op: str
    args: Mapping[str, object]
    location: Location

    @property
    def path(self) -> tuple[str, int]:
        """Its path in the document, for problems located at the edit or below it."""
        return ("edits", self.index)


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
    edits: tuple[EditSpec, ...]
    checks: Mapping[str, object]
    source: Source

    @property
    def file(self) -> str:
        return self.source.file

    @classmethod
    def of(cls, variant: Variant) -> Scenario:
        source = variant.source
        data = source.data
        scene = data.get("scene") or None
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
            edits=tuple(
                EditSpec(
                    index=i,
                    op=spec["op"],
                    args=MappingProxyType(spec),
                    location=Location.of(source, ("edits", i)),
                )
                for i, spec in enumerate(data.get("edits", []))
            ),
            checks=MappingProxyType(data.get("checks", {})),
            source=source,
        )
