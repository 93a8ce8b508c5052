"""The scenario compiler: load -> validate -> expand sweeps -> bind to the scene -> apply edits -> rebuild
the heterograph -> graph-level edits -> plausibility checks. Each stage is a function; problems carry
file:line:column and are collected across the whole file before anything fails.

Scene edits run in the file's order on the `Scene`; the heterograph is then rebuilt from the edited Scene with
the paper's edge rules, and graph-level edits (`drop_edges`) act on it last, whatever their place in the list.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.map_expansion.map_api import NuScenesMap
from torch_geometric.data import HeteroData

import dsl.edits  # noqa: F401  (registers every edit)
from dsl.compose import load_document
from dsl.context import EditContext, EditFailed
from dsl.edits.registry import GRAPH_EDITS, SCENE_EDITS
from dsl.errors import Problem, ScenarioError, suggest
from dsl.plausibility import check_scene
from dsl.source import Source
from dsl.sweeps import Variant, expand
from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.graph import build_heterograph

PREDICTION_SPLITS = ("mini_train", "mini_val", "train", "train_val", "val")


@dataclass(frozen=True)
class CompiledVariant:
    """One variant ready for the model: the factual base, the edited Scene and its graph, and what happened."""

    variant: Variant
    base: Scene
    scene: Scene
    graph: HeteroData
    provenance: tuple[str, ...]
    warnings: tuple[Problem, ...] = ()


@dataclass
class SceneProvider:
    """Factual Scenes by (dataroot, version, token), with the devkit loaded once per dataset."""

    default_dataroot: str | None = None
    default_version: str | None = None
    _datasets: dict = field(default_factory=dict, repr=False)
    _scenes: dict = field(default_factory=dict, repr=False)

    def _dataset(self, dataroot, version):
        key = (dataroot, version)
        if key not in self._datasets:
            nusc = open_nuscenes(dataroot, version)
            tokens = [t for s in PREDICTION_SPLITS for t in _split_or_empty(s, nusc.dataroot)]
            location = nusc.log[0]["location"] if nusc.log else None
            self._datasets[key] = (
                SceneExtractor(nusc),
                set(tokens),
                NuScenesMap(nusc.dataroot, location) if location else None,
            )
        return self._datasets[key]

    def bind(self, source: Source) -> tuple[Scene, NuScenesMap | None]:
        spec = source.data.get("scene")
        if not spec:
            raise ScenarioError(
                [source.problem(("scene",), "no base scene", expected="scene: {token: INSTANCE_SAMPLE}")]
            )
        dataroot = spec.get("dataroot", self.default_dataroot)
        if dataroot is not None and not Path(dataroot).is_absolute():
            dataroot = str((Path(source.file).parent / dataroot).resolve())
        try:
            extractor, tokens, nusc_map = self._dataset(dataroot, spec.get("version", self.default_version))
        except UserError as exc:
            raise ScenarioError(
                [source.problem(("scene", "dataroot"), f"cannot open the dataset: {exc}")]
            ) from None
        token = spec["token"]
        if token not in tokens:
            close = suggest(token, tokens)
            same_instance = sorted(t for t in tokens if t.split("_")[0] == token.split("_")[0])[:3]
            raise ScenarioError([source.problem(("scene", "token"), "no such prediction token in the dataset",
                                                found=token, suggestion=close or (same_instance[0] if same_instance else None),
                                                expected=f"one of the {len(tokens)} tokens of its splits")])  # fmt: skip
        key = (dataroot, spec.get("version"), token)
        if key not in self._scenes:
            self._scenes[key] = extractor.scene(token)
        return self._scenes[key], nusc_map


def _split_or_empty(split: str, dataroot: str) -> list[str]:
    try:
        return get_prediction_challenge_split(split, dataroot=dataroot)
    except FileNotFoundError:
        return []


def apply_edits(base: Scene, variant: Variant) -> tuple[Scene, list, list[Problem], set[str]]:
    """Scene edits in order; returns (scene, graph edits to apply after building, problems, moved agents)."""
    data = variant.source.data
    scene, graph_edits, problems, moved = base, [], [], set()
    for i, spec in enumerate(data.get("edits", [])):
        ctx = EditContext(variant.source, ("edits", i), int(data.get("seed", 0)), variant.id, moved=moved)
        op = spec["op"]
        if op in GRAPH_EDITS:
            graph_edits.append((spec, ctx))
            continue
        with contextlib.suppress(EditFailed):  # its problems are in ctx.problems; later edits still run
            scene = SCENE_EDITS[op](scene, spec, ctx)
        problems += ctx.problems
    return scene, graph_edits, problems, moved


def compile_variant(variant: Variant, provider: SceneProvider) -> CompiledVariant:
    base, nusc_map = provider.bind(variant.source)
    scene, graph_edits, problems, moved = apply_edits(base, variant)
    graph = build_heterograph(scene)
    provenance = list(scene.provenance)
    for spec, ctx in graph_edits:
        with contextlib.suppress(EditFailed):
            graph, line = GRAPH_EDITS[spec["op"]](graph, spec, ctx)
            provenance.append(line)
        problems += ctx.problems

    def on_drivable(xy: np.ndarray) -> bool:
        return bool(nusc_map.record_on_point(float(xy[0]), float(xy[1]), "drivable_area"))

    problems += check_scene(base, scene, moved, variant.source, variant.source.data.get("checks", {}),
                            on_drivable if nusc_map is not None else None)  # fmt: skip
    errors = [p for p in problems if p.severity == "error"]
    if errors:
        raise ScenarioError(problems)
    return CompiledVariant(variant, base, scene, graph, tuple(provenance), tuple(problems))


def compile_file(path: str | Path, provider: SceneProvider | None = None) -> list[CompiledVariant]:
    """Every variant of a scenario file, compiled; all problems of all variants in one ScenarioError."""
    provider = provider or SceneProvider()
    source = load_document(path)
    compiled, problems = [], []
    for variant in expand(source):
        try:
            compiled.append(compile_variant(variant, provider))
        except ScenarioError as exc:
            problems += [p for p in exc.problems if p not in problems]
    if problems:
        raise ScenarioError(problems)
    return compiled
