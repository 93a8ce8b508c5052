"""The scenario compiler: load -> validate -> expand sweeps -> bind to the scene -> apply edits -> rebuild
the heterograph -> graph-level edits -> plausibility checks. Each stage is a function; problems carry
file:line:column and are collected across the whole file before anything fails.

Scene edits run in the file's order on the `Scene`; the heterograph is then rebuilt from the edited Scene with
the paper's edge rules, and graph-level edits (`drop_edges`) act on it last, whatever their place in the list.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import dsl.edits  # noqa: F401  (registers every edit)
from dsl.compose import load_document
from dsl.context import EditContext, EditFailed
from dsl.edits.registry import GRAPH_EDITS, SCENE_EDITS
from dsl.expectations import Expectation, parse_expectations
from dsl.plausibility import check_scene
from dsl.scenario import Scenario
from dsl.sweeps import Variant, expand
from dsl.world import WorldChange, world_change
from xhgp.data.provider import Dataset, SceneProvider, UnknownToken
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.problems import Problem, ScenarioError
from xhgp.yaml_source import Source, path_problem

if TYPE_CHECKING:
    from torch_geometric.data import HeteroData

__all__ = [
    "CompiledVariant",
    "SceneProvider",
    "apply_edits",
    "bind",
    "compile_file",
    "compile_on",
    "compile_variant",
]


@dataclass(frozen=True, eq=False, kw_only=True)
class CompiledVariant:
    """One variant ready for the model: the factual base, the edited Scene and its graph, and what happened.

    graph: the heterograph of the edited Scene, built when first read (a check that needs only the Scene
    never imports PyG), or at compile time by the graph-level edits that act on it; edited_agents: {agent id: "inserted" | "moved"} for every agent an edit placed or moved (the focal agent
    included when an edit moved it); expectations: the variant's parsed `expect:` list; dataset: where the
    factual sample came from."""

    variant: Variant
    scenario: Scenario  # the variant, typed (`dsl.scenario`): what the edits were applied from
    base: Scene
    scene: Scene
    edited_graph: HeteroData | None = None  # what graph-level edits made; None: none ran
    graph_provenance: tuple[str, ...] = ()  # what graph-level edits did (scene edits: scene.provenance)
    warnings: tuple[Problem, ...] = ()
    edited_agents: dict[str, str] = field(default_factory=dict)
    expectations: tuple[Expectation, ...] = ()
    dataset: Dataset | None = None
    world: tuple[WorldChange, ...] = ()  # what each edit did to the world (dsl.world), in the file's order

    @cached_property
    def graph(self) -> HeteroData:
        """The variant's heterograph: the graph edits' result, else built from the edited Scene once."""
        if self.edited_graph is not None:
            return self.edited_graph
        from xhgp.graph import build_heterograph

        return build_heterograph(self.scene)

    @property
    def provenance(self) -> tuple[str, ...]:
        """Every edit's line, in the order they were applied (scene edits, then graph edits)."""
        return (*self.scene.provenance, *self.graph_provenance)

    @property
    def model_seed(self) -> int:
        """The run seed of the model's sampling (the file's `model_seed`, default 0)."""
        return self.scenario.model_seed


def bind(source: Source, provider: SceneProvider) -> tuple[Scene, Dataset]:
    """The factual Scene a file names and its dataset (whose maps are each scene's own); problems located
    at `scene:`."""
    spec = source.data.get("scene")
    if not spec:
        raise ScenarioError(
            [source.problem(("scene",), "no base scene", expected="scene: {token: INSTANCE_SAMPLE}")]
        )
    dataroot = spec.get("dataroot")
    problem = path_problem(source, ("scene", "dataroot"), dataroot)
    if problem:
        raise ScenarioError([problem])
    if dataroot is not None and not Path(dataroot).is_absolute():
        dataroot = str((Path(source.file).parent / dataroot).resolve())
    try:
        dataset = provider.dataset(dataroot, spec.get("version")).open()
    except UserError as exc:
        raise ScenarioError(
            [source.problem(("scene", "dataroot"), f"cannot open the dataset: {exc}")]
        ) from None
    token = spec["token"]
    try:
        scene = dataset.scene(token)
    except UnknownToken as exc:
        raise ScenarioError(
            [
                source.problem(
                    ("scene", "token"),
                    "no such prediction token in the dataset",
                    found=token,
                    suggestion=exc.suggestions[0] if exc.suggestions else None,
                    expected=f"one of the {exc.known} tokens of its splits",
                )
            ]
        ) from None
    except UserError as exc:
        raise ScenarioError([source.problem(("scene", "token"), str(exc))]) from None
    return scene, dataset


LANE_OPS = ("drop_lanes", "lane_recall")


def apply_edits(
    base: Scene, scenario: Scenario, world: list[WorldChange] | None = None
) -> tuple[Scene, list, list[Problem], dict[str, int], int | None]:
    """Scene edits in order; returns (scene, graph edits to apply after building, problems, moved agents ->
    the edit that moved them, the last lane edit that dropped nodes). Each edit's effect on the world is
    appended to `world` when given."""
    scene, graph_edits, problems, moved, lane_edit = base, [], list(scenario.problems), {}, None
    for edit in scenario.edits:
        i, op = edit.index, edit.op
        ctx = EditContext(
            scenario.source, edit.path, scenario.seed, scenario.variant_id, moved=moved, sample=base.token
        )
        if op in GRAPH_EDITS:
            graph_edits.append((edit, ctx))
            if world is not None:
                world.append(WorldChange(i, op, "perception"))
            continue
        before = scene
        try:
            scene = SCENE_EDITS[op](scene, edit, ctx)
        except EditFailed:  # its problems are in ctx.problems; later edits still run
            problems += ctx.problems
            continue
        if op in LANE_OPS and len(scene.lanes) < len(before.lanes):
            lane_edit = i
        if world is not None:
            world.append(world_change(edit, before, scene))
        problems += ctx.problems
    return scene, graph_edits, problems, moved, lane_edit


def compile_variant(variant: Variant, provider: SceneProvider) -> CompiledVariant:
    """A variant on the sample its file names."""
    base, dataset = bind(variant.source, provider)
    return compile_on(variant, base, dataset)


def compile_on(variant: Variant, base: Scene, dataset: Dataset) -> CompiledVariant:
    """A variant's edits applied to `base`, any factual Scene of `dataset` (a study applies one file's edits
    to every sample of a split); raises ScenarioError with every problem."""
    world: list[WorldChange] = []
    scenario = Scenario.of(variant)
    scene, graph_edits, problems, moved, lane_edit = apply_edits(base, scenario, world)
    graph = None
    if graph_edits:
        from xhgp.graph import build_heterograph

        graph = build_heterograph(scene)
    provenance = []
    for edit, ctx in graph_edits:
        with contextlib.suppress(EditFailed):
            graph, line = GRAPH_EDITS[edit.op](graph, edit, ctx)
            provenance.append(line)
        problems += ctx.problems
    try:
        areas = dataset.areas(base.map_name)
    except UserError as exc:
        raise ScenarioError([variant.source.problem(("scene",), str(exc))]) from None
    problems += check_scene(base, scene, moved, variant.source, scenario.checks, areas, lane_edit)
    expectations, expectation_problems = parse_expectations(variant.source)
    problems += expectation_problems
    errors = [p for p in problems if p.severity == "error"]
    if errors:
        raise ScenarioError(problems)
    present = {a.instance_token for a in (base.focal, *base.agents)}
    edited = {a: "moved" if a in present else "inserted" for a in sorted(moved)}
    return CompiledVariant(
        variant=variant,
        scenario=scenario,
        base=base,
        scene=scene,
        edited_graph=graph,
        graph_provenance=tuple(provenance),
        warnings=tuple(problems),
        edited_agents=edited,
        expectations=tuple(expectations),
        dataset=dataset,
        world=tuple(sorted(world, key=lambda w: w.edit)),
    )


def compile_file(path: str | Path, provider: SceneProvider | None = None) -> list[CompiledVariant]:
    """Every variant of a scenario file, compiled; all problems of all variants in one ScenarioError.

    Once variants fail, a failing variant that adds no new problem stops the compilation: a problem outside
    the sweep repeats in every variant, and compiling 2,000 of them to say it 2,000 times took a minute. The
    variants not compiled are counted in a warning; fixing what is shown and checking again shows the rest."""
    provider = provider or SceneProvider()
    source = load_document(path)
    variants = expand(source)
    compiled, problems = [], []
    for n, variant in enumerate(variants):
        try:
            compiled.append(compile_variant(variant, provider))
        except ScenarioError as exc:
            new = [p for p in exc.problems if p not in problems]
            problems += new
            if not new and n + 1 < len(variants):
                rest = len(variants) - n - 1
                problems.append(
                    source.problem(
                        ("sweep",),
                        f"{rest} more variant(s) not compiled: they would repeat the problems above",
                        severity="warning",
                    )
                )
                break
    if problems:
        raise ScenarioError(problems)
    return compiled
