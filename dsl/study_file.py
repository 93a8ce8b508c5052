"""Study files (`xhgp cf study`): which samples, which scenarios, which checkpoint - parsed into a typed
`StudySpec`, every problem located in the file (schema `dsl/schema/study-1.schema.json`, docs/studies.md).

A study applies scenarios to every selected sample of a split: each scenario (a file, or one written inline)
is expanded into its variants as `xhgp cf run` would, and its `scene:` is replaced by each sample in turn.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dsl.compose import load_document
from dsl.expectations import parse_expectations
from dsl.seeds import model_seed_of
from dsl.sweeps import Variant, expand
from dsl.units import UnitError, quantity
from dsl.validate import validate
from xhgp.metrics.measures import STUDY_METRICS
from xhgp.problems import Problem, ScenarioError
from xhgp.yaml_source import Source, load_source, path_problem

STUDY_SCHEMA = "study-1.schema.json"
METRICS = STUDY_METRICS  # a study's aggregates (xhgp.metrics.measures)
LATERAL_TURN_M = 2.0  # the recorded future ends this far to the side: a turn
MOVING_M = 2.0  # moves at least this far in 6 s
STANDING_MPS = 0.5


@dataclass(frozen=True)
class StudyScenario:
    """One scenario of a study: its group name, its variants, and the samples it applies to (empty: every
    selected sample; a search's failure file applies to its own sample only)."""

    name: str
    variants: tuple[Variant, ...]
    tokens: tuple[str, ...] = ()


@dataclass(frozen=True)
class SampleFilter:
    """Which tokens of a split a study takes (all given conditions hold), then every N-th, then at most N."""

    split: str
    tokens: tuple[str, ...] = ()
    category: str | None = None
    min_speed: float | None = None
    max_speed: float | None = None
    situation: str | None = None
    every: int = 1
    limit: int | None = None

    def accepts(self, category: str, speed: float, future: np.ndarray) -> bool:
        """Whether a sample with this focal category, current speed (m/s) and recorded future ([12, 2] agent
        frame) is taken."""
        if self.category and not fnmatch.fnmatchcase(category, self.category):
            return False
        if self.min_speed is not None and speed < self.min_speed:
            return False
        if self.max_speed is not None and speed > self.max_speed:
            return False
        return self.situation is None or situation_of(speed, future) == self.situation


def situation_of(speed: float, future: np.ndarray) -> str:
    """What a recorded future does: stopped (moves less than 2 m in 6 s), starting (from under 0.5 m/s),
    turn (ends 2 m or more to the side) or straight."""
    future = np.asarray(future, dtype=float).reshape(-1, 2)
    if len(future) == 0 or np.hypot(*future[-1]) < MOVING_M:
        return "stopped"
    if speed < STANDING_MPS:
        return "starting"
    return "turn" if abs(future[-1, 0]) >= LATERAL_TURN_M else "straight"


@dataclass(frozen=True)
class StudySpec:
    """A parsed study file. Paths are absolute; `settings_key` hashes everything that changes a result."""

    file: str
    name: str
    description: str
    dataroot: str | None
    version: str | None
    samples: SampleFilter
    checkpoint: str | None
    model_seed: int
    samples_per_prediction: int | None
    scenarios: tuple[StudyScenario, ...]
    aggregates: tuple[str, ...]
    resamples: int
    confidence: float
    figure_parameter: str | None
    figure_metric: str
    figure_title: str
    most_affected: int
    settings: dict = field(default_factory=dict, repr=False)
    source: Source | None = field(default=None, repr=False, compare=False)  # the file, with positions

    @property
    def variants(self) -> list[tuple[str, Variant]]:
        """(study variant id `scenario/variant-id`, variant) of every scenario, in file order."""
        return [(f"{s.name}/{v.id}", v) for s in self.scenarios for v in s.variants]

    def variants_of(self, token: str) -> list[tuple[str, Variant]]:
        """The variants that apply to the sample `token`, as `variants` names them."""
        return [
            (f"{s.name}/{v.id}", v)
            for s in self.scenarios
            if not s.tokens or token in s.tokens
            for v in s.variants
        ]

    def settings_key(self, checkpoint_digest: str, code_version: int) -> str:
        """A 16-hex-digit key of the settings that change a study's numbers, with the checkpoint's digest and
        the code version."""
        blob = json.dumps(
            {**self.settings, "checkpoint": checkpoint_digest, "code": code_version},
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _sub_source(source: Source, prefix: tuple, data: dict) -> Source:
    """The inline scenario at `prefix` of the study file as a Source of its own (positions kept)."""
    n = len(prefix)
    positions = {p[n:]: where for p, where in source.positions.items() if p[:n] == prefix}
    return Source(source.file, data, positions)


def _is_checkpoint_name(text: str) -> bool:
    """A bare name (`xhgp-town-2026-12`: no folder, no suffix) names a shipped checkpoint, not a file."""
    return "/" not in text and Path(text).suffix == ""


def is_study_file(path: str | Path) -> bool:
    """Whether a YAML file is a study file (it has `samples:` and `scenarios:`) rather than a scenario file;
    False for a file that cannot be read or parsed (the scenario checks then report why)."""
    try:
        data = load_source(path).data
    except ScenarioError:
        return False
    return isinstance(data, dict) and "samples" in data and "scenarios" in data


def _file_problem(source: Source, path: tuple, name: str, here: Path) -> Problem | None:
    """A scenario `file:` that cannot be opened, located at the study's line that names it."""
    problem = path_problem(source, path, name)
    if problem:
        return problem
    target = here / name
    try:
        if target.is_file():
            return None
        what = "no such file" if not target.exists() else "not a regular file"
    except (OSError, ValueError) as exc:
        what = f"cannot read it ({exc})"
    return source.problem(
        path, f"scenario file {name!r}: {what}", expected="a scenario file, relative to the study file"
    )


def _load_scenario_file(source: Source, path: tuple, target: Path) -> Source:
    """A study's scenario file; a problem of the file as a whole (unreadable, too big) is located at the
    study's line that names it."""
    try:
        return load_document(target)
    except ScenarioError as exc:
        raise ScenarioError(
            [
                source.problem(
                    path, f"scenario file {str(target)!r}: {p.message}", expected=p.expected, found=p.found
                )
                if p.line == 0 and p.file == str(target)
                else p
                for p in exc.problems
            ]
        ) from None


def load_study(path: str | Path) -> StudySpec:
    """Read, validate and expand a study file; every problem of the file and its scenarios at once."""
    path = Path(path)
    source = load_source(path)
    problems = validate(source, schema_file=STUDY_SCHEMA)
    data = source.data
    if not isinstance(data, dict):
        raise ScenarioError(problems)
    here = path.resolve().parent
    items = data.get("scenarios") if isinstance(data.get("scenarios"), list) else []
    scenarios, settings_docs = _scenarios(source, items, here, problems)
    names = [item.get("name") for item in items if isinstance(item, dict)]
    for i, name in enumerate(names):
        if name in names[:i]:
            problems.append(source.problem(("scenarios", i, "name"), f"two scenarios are named {name!r}"))
    if problems:
        raise ScenarioError(sorted(problems, key=lambda p: (p.line, p.column)))
    samples = data["samples"]
    speeds, confidence = _sample_speeds_and_confidence(source, data, problems)
    for where, value in (
        (("samples", "dataroot"), samples.get("dataroot")),
        (("checkpoint",), data.get("checkpoint")),
    ):
        problem = path_problem(source, where, value)
        if problem:
            problems.append(problem)
    if problems:
        raise ScenarioError(problems)
    dataroot = samples.get("dataroot")
    if dataroot is not None and not Path(dataroot).is_absolute():
        dataroot = str((here / dataroot).resolve())
    checkpoint = data.get("checkpoint")
    if checkpoint is not None and not Path(checkpoint).is_absolute() and not _is_checkpoint_name(checkpoint):
        checkpoint = str((here / checkpoint).resolve())
    selection = SampleFilter(
        samples["split"],
        tuple(samples.get("tokens", ())),
        samples.get("category"),
        speeds.get("min_speed"),
        speeds.get("max_speed"),
        samples.get("situation"),
        samples.get("every", 1),
        samples.get("limit"),
    )
    first = scenarios[0].variants[0].params if scenarios and scenarios[0].variants else {}
    settings = {
        "dataroot": dataroot,
        "version": samples.get("version"),
        "samples": selection.__dict__,
        "model_seed": model_seed_of(data),
        "samples_per_prediction": data.get("samples_per_prediction"),
        "scenarios": settings_docs,
    }
    figure = data.get("figure", {})
    return StudySpec(
        str(path),
        data["name"],
        data.get("description", ""),
        dataroot,
        samples.get("version"),
        selection,
        checkpoint,
        model_seed_of(data),
        data.get("samples_per_prediction"),
        tuple(scenarios),
        tuple(data.get("aggregates", METRICS)),
        int(data.get("bootstrap", {}).get("resamples", 2000)),
        confidence,
        figure.get("parameter", next(iter(first), None)),
        figure.get("metric", "minADE_5"),
        figure.get("title", ""),
        int(data.get("most_affected", 5)),
        settings,
        source,
    )


def _scenarios(
    source: Source, items: list, here: Path, problems: list
) -> tuple[list[StudyScenario], list[dict]]:
    """Each scenario of the study (a file or inline) expanded into its variants, and its settings document;
    the problems of every one of them are added to `problems` (checked even when the rest has problems)."""
    scenarios, settings_docs = [], []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            continue
        try:
            doc = _scenario_source(source, i, item, here, problems)
            if doc is None:
                continue
            variants = tuple(expand(doc))
            found = list(dict.fromkeys(p for v in variants for p in parse_expectations(v.source)[1]))
            if found:
                raise ScenarioError(found)
        except ScenarioError as exc:
            problems += exc.problems
            continue
        scenarios.append(StudyScenario(item["name"], variants))
        settings_docs.append({"name": item["name"], "variants": [v.source.data for v in variants]})
    return scenarios, settings_docs


def scenario_documents(spec: StudySpec) -> list[tuple[str, Source]]:
    """(name, document) of each scenario of a loaded study as written: its sweep not expanded, positions
    kept (an inline scenario's at its place in the study file)."""
    source = spec.source if spec.source is not None else load_source(Path(spec.file))
    here = Path(spec.file).resolve().parent
    found: list[Problem] = []
    documents = []
    for i, item in enumerate(source.data.get("scenarios", [])):
        doc = _scenario_source(source, i, item, here, found)
        if doc is not None:
            documents.append((item["name"], doc))
    if found:
        raise ScenarioError(found)
    return documents


def _scenario_source(source: Source, i: int, item: dict, here: Path, problems: list):
    """The Source of scenario `i` (its file, or its inline `scenario:` as a document of its own); None when
    there is none (a problem is added where that is an error)."""
    if isinstance(item.get("file"), str):
        missing = _file_problem(source, ("scenarios", i, "file"), item["file"], here)
        if missing:
            problems.append(missing)
            return None
        return _load_scenario_file(source, ("scenarios", i, "file"), here / item["file"])
    if not isinstance(item.get("scenario"), dict):
        return None
    if "scene" in item["scenario"]:
        problems.append(
            source.problem(
                ("scenarios", i, "scenario", "scene"),
                "a study's scenarios take their scene from its samples",
                suggestion="remove scene:",
            )
        )
        return None
    inline = {"version": 1, "name": item["name"], **item["scenario"]}
    doc = _sub_source(source, ("scenarios", i, "scenario"), inline)
    found = validate(doc, allow_refs=True)
    if found:
        raise ScenarioError(found)
    return doc


def _sample_speeds_and_confidence(source: Source, data: dict, problems: list) -> tuple[dict, float]:
    """(`samples:`' min_speed / max_speed in m/s, the bootstrap confidence level), problems added."""
    samples = data["samples"]
    speeds = {}
    for key in ("min_speed", "max_speed"):
        if key in samples:
            try:
                speeds[key] = quantity(samples[key], "speed")
            except UnitError as exc:
                problems.append(source.problem(("samples", key), str(exc), expected=exc.expected))
    boot = data.get("bootstrap", {})
    try:
        confidence = quantity(boot.get("confidence", 0.95), "fraction")
        if not 0.5 <= confidence < 1.0:
            raise UnitError(
                f"{boot.get('confidence')!r} is not a confidence level", "between 50 % and 99.9 %"
            )
    except UnitError as exc:
        problems.append(source.problem(("bootstrap", "confidence"), str(exc), expected=exc.expected))
        confidence = 0.95
    return speeds, confidence
