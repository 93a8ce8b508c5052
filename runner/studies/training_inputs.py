"""What `xhgp cf training-data` makes its samples from: a study file (its scenarios on every selected sample of
a training split), or the failure files `xhgp cf search` wrote (each one's edits on its own sample only), as
one `StudySpec`.

Failure files are scenario files with their sample fixed (`scene: {dataroot, token}`) and their parameters
set. They must all name one town dataroot, never the demo's, and samples of a training split: hard
counterfactuals are mined from train, never from what the lab measures on.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from dsl.compose import load_document
from dsl.study_file import SampleFilter, StudyScenario, StudySpec, is_study_file, load_study
from dsl.sweeps import expand
from xhgp.constants import MEASURED_SPLITS
from xhgp.data.demo import is_demo_dataroot
from xhgp.data.provider import SceneProvider
from xhgp.errors import UserError
from xhgp.problems import ScenarioError
from xhgp.yaml_source import Source

FAILURES_FOLDER = "failures"  # where `xhgp cf search` writes them in its output folder


def failure_files(paths: Sequence[str | Path]) -> list[Path]:
    """The scenario files named by `paths`: files as given; in a folder, the `failures/*.yaml` of every search
    below it (a search's output folder, or a study search's with one per sample), or else its `*.yaml`."""
    files: list[Path] = []
    for path in map(Path, paths):
        if path.is_dir():
            found = sorted(path.rglob(f"{FAILURES_FOLDER}/*.yaml")) or sorted(path.glob("*.yaml"))
            if not found:
                raise UserError(
                    f"{path}: no failure files in it (*.yaml, or {FAILURES_FOLDER}/*.yaml of a search's output "
                    "folder): give the folder `xhgp cf search --out` wrote, or its files"
                )
            files += found
        elif path.is_file():
            files.append(path)
        else:
            raise UserError(f"{path}: no such file or folder")
    return files


def training_spec(paths: Sequence[str | Path], provider: SceneProvider | None = None) -> StudySpec:
    """The study a training-data run makes: one study file as it is, or failure files (or folders of them)."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise UserError("give a study file, or the failure files of `xhgp cf search` (or its output folder)")
    if len(paths) == 1 and paths[0].is_file() and is_study_file(paths[0]):
        return load_study(paths[0])
    files = failure_files(paths)
    studies = [f for f in files if is_study_file(f)]
    if studies:
        raise UserError(
            f"{studies[0]} is a study file: give one study file alone, or only failure (scenario) files"
        )
    return failure_study(files, provider or SceneProvider())


def _scene_of(source: Source) -> dict:
    scene = source.data.get("scene") if isinstance(source.data, dict) else None
    if not isinstance(scene, dict) or "token" not in scene:
        raise ScenarioError(
            [
                source.problem(
                    ("scene",) if scene else (),
                    "a failure file names its sample, and this one does not",
                    expected="scene: {dataroot: TOWN, token: INSTANCE_SAMPLE}, as `xhgp cf search` writes it",
                )
            ]
        )
    return scene


def _dataroot_of(source: Source, scene: dict) -> str:
    where = ("scene", "dataroot") if "dataroot" in scene else ("scene",)
    dataroot = scene.get("dataroot")
    if dataroot is not None and not Path(dataroot).is_absolute():
        dataroot = str((Path(source.file).parent / dataroot).resolve())
    if dataroot is None or is_demo_dataroot(dataroot):
        raise ScenarioError(
            [
                source.problem(
                    where,
                    "counterfactual training data is never made from the demo dataroot (the lab measures on it)",
                    hint="search a town's train split (scene: {dataroot: data/town-train, token: ...}) and "
                    "give those failures",
                )
            ]
        )
    return dataroot


def failure_study(files: Sequence[Path], provider: SceneProvider) -> StudySpec:
    """A study of each failure file's variants on its own sample; every problem located in its file."""
    sources = [load_document(f) for f in files]
    scenes = [_scene_of(s) for s in sources]
    roots = [_dataroot_of(s, scene) for s, scene in zip(sources, scenes, strict=True)]
    for source, root, scene in zip(sources, roots, scenes, strict=True):
        if root != roots[0] or scene.get("version") != scenes[0].get("version"):
            raise ScenarioError(
                [
                    source.problem(
                        ("scene",),
                        f"one training-data run reads one dataset: {sources[0].file} names {roots[0]} "
                        f"{scenes[0].get('version') or ''}, this file {root} {scene.get('version') or ''}",
                        hint="run cf training-data once per dataset",
                    )
                ]
            )
    version = scenes[0].get("version")  # every file's, as checked above
    dataset = provider.dataset(roots[0], version)
    split_of = {t: name for name, tokens in dataset.splits.items() for t in tokens}
    splits = set()
    scenarios, settings_docs, seen = [], [], set()
    for source, scene in zip(sources, scenes, strict=True):
        token = scene["token"]
        split = split_of.get(token)
        if split is None or split in MEASURED_SPLITS:
            what = f"is in split {split}" if split else "is in no split of the dataset"
            raise ScenarioError(
                [
                    source.problem(
                        ("scene", "token"),
                        f"sample {token} {what}: counterfactual training data comes from train splits only, "
                        f"never {', '.join(MEASURED_SPLITS)}",
                        hint="search samples of the town's train split",
                    )
                ]
            )
        splits.add(split)
        variants = tuple(v for v in expand(source) if (token, v.id) not in seen)
        seen |= {(token, v.id) for v in variants}
        if not variants:
            continue  # the same failure, found by another predictor
        name = str(source.data.get("name") or Path(source.file).stem)
        scenarios.append(StudyScenario(name, variants, (token,)))
        settings_docs.append({"name": name, "token": token, "variants": [v.source.data for v in variants]})
    if len(splits) > 1:
        raise UserError(
            f"the failure files name samples of splits {', '.join(sorted(splits))}: give those of one split"
        )
    tokens = tuple(dict.fromkeys(t for s in scenarios for t in s.tokens))
    selection = SampleFilter(splits.pop(), tokens)
    settings = {
        "dataroot": roots[0],
        "version": version,
        "samples": selection.__dict__,
        "failures": settings_docs,
    }
    return StudySpec(
        file=str(files[0]),
        name="search-failures",
        description=f"{len(files)} failure files of xhgp cf search",
        dataroot=roots[0],
        version=version,
        samples=selection,
        checkpoint=None,
        model_seed=0,
        samples_per_prediction=None,
        scenarios=tuple(scenarios),
        aggregates=(),
        resamples=0,
        confidence=0.95,
        figure_parameter=None,
        figure_metric="minADE_5",
        figure_title="",
        most_affected=0,
        settings=settings,
        source=None,
    )
