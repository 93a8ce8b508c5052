"""Counterfactual training data (`xhgp cf training-data STUDY_FILE`): the DSL's world edits applied to
training samples of the town, each labelled with the re-simulated future of its focal agent.

A study file names the samples (a town dataroot and a training split; never val, train_val or mini_val:
they are what the lab measures on) and the scenarios (world edits: remove the leader, insert a stopped or a
slower vehicle ahead, a pedestrian on the crosswalk, ...); the failure files of `xhgp cf search` can stand in
for it, each applied to its own sample (`runner.studies.training_inputs`). For every sample the driver takes its variants
(all, or `variants_per_sample` of them drawn per sample from a stream seeded by the study seed and the
token), compiles each onto the factual Scene with the DSL (so the plausibility checks hold), re-simulates
the edited world with SUMO (one replay per worker, forked at each sample) and keeps the edited Scene with
the simulated focal future as its label and the ground-truth traversal recomputed along it.

The output folder is keyed by its inputs (the study's settings, the dataset's fingerprint, this code's
version): one `entries/<token>.json.gz` per sample holds every variant's labelled Scene or why it was
refused, written atomically as each block of samples comes back, so an interrupted run resumes. `packed.pt`
holds the labelled graphs that training reads (`counterfactual_data:` in a training config), each agent
node with its simulated future and box for the interaction term of the loss; `summary.json` says what was
made and refused, and how long it took. Work goes out in time-ordered blocks of samples over the study
executors (local processes, Ray).
"""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import re
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from dsl.compiler import CompiledVariant, compile_on
from dsl.study_file import StudySpec
from runner.ground_truth import SIMULATED, ground_truths, plan
from runner.output_folder import FolderLock
from runner.studies.executors import make_executor
from runner.studies.preflight import check_study
from runner.studies.study import select_samples
from runner.studies.training_inputs import training_spec
from xhgp.constants import MEASURED_SPLITS
from xhgp.data.cache import dataset_fingerprint
from xhgp.data.demo import cache_root, is_demo_dataroot
from xhgp.data.provider import SceneProvider
from xhgp.data.scene import Scene
from xhgp.data.traversal import ground_truth_traversal
from xhgp.errors import UserError
from xhgp.finite_json import strict_dumps, with_reasons
from xhgp.packed_graphs import field_tensors, graph_fields_with, pack_fields
from xhgp.problems import ScenarioError
from xhgp.resim.resimulate import Resimulator, sample_step, usable_cores
from xhgp.seeds import derived_seed
from xhgp.synth.resim_bundle import open_bundle

if TYPE_CHECKING:
    from nuscenes import NuScenes

    from xhgp.data.provider import Dataset


# Bump when what a sample's entry holds changes; 3: a moving inserted vehicle keeps its declared speed as its
# top speed in re-simulation.
CODE_VERSION = 3
BLOCK_SAMPLES = 32  # samples per work item: one re-simulation batch
ENTRY_SUFFIX = ".json.gz"
ENTRY_COMPRESSION = 1  # gzip level of an entry: level 9 takes about five times as long for 18 % less space
SEPARATOR = "|"  # between the variant id and the sample token in a packed training token


@dataclass(frozen=True)
class DataArgs:
    """What a worker process needs (picklable)."""

    files: tuple[str, ...]  # one study file, or failure files (`runner.studies.training_inputs`)
    variants_per_sample: int = 0  # 0: every variant of the file on every sample
    threads: int = 0
    branches: int = 1  # re-simulations at once in this worker's replay (the cores shared out over workers)


@dataclass(frozen=True)
class CounterfactualData:
    """A finished (or resumed) run: where it is, what it holds and how long this run took.

    made: {variant id: labelled samples}; refused: {variant id: {reason: samples}}."""

    directory: Path
    samples: int  # factual samples selected
    evaluated: int  # of those, done by this run (the rest came from an earlier one)
    made: dict[str, int]
    refused: dict[str, dict[str, int]]
    seconds: float
    packed: Path = field(default=Path())

    @property
    def total(self) -> int:
        """Labelled samples made, over every scenario."""
        return sum(self.made.values())


def _reason(text: str) -> str:
    """A refusal's reason with its sample-specific numbers and ids masked, so equal reasons count together."""
    text = re.sub(r"\b[0-9a-f]{12,}\b", "<id>", text)
    return re.sub(r"-?\d+(\.\d+)?", "#", text)[:200]


def chosen_variants(spec: StudySpec, token: str, count: int) -> list[tuple[str, object]]:
    """The variants tried on one sample, in order: every one (count 0), or all in an order drawn from the
    stream of (study seed, token); the first `count` that compile are kept."""
    variants = spec.variants_of(token)
    if count <= 0:
        return variants
    rng = np.random.default_rng(derived_seed(int(spec.model_seed), f"training-data/{token}"))
    return [variants[i] for i in rng.permutation(len(variants))]


class CounterfactualWorker:
    """Built once per process: the study, the dataset and one re-simulator; `evaluate` labels a block."""

    def __init__(self, args: DataArgs) -> None:
        import torch

        if args.threads:
            torch.set_num_threads(args.threads)
        self.args = args
        self.spec = training_spec(args.files)
        self.dataset = SceneProvider().dataset(self.spec.dataroot, self.spec.version)
        self.root = self.dataset.nusc.dataroot
        self.bundle = open_bundle(self.root)
        self.resim = Resimulator(self.bundle, args.branches)

    def evaluate(self, block: tuple[str, ...]) -> LabelledBlock:
        """Every sample's entry and the graph fields of its labelled variants, for a block."""
        out: dict[str, dict[str, dict]] = {t: {} for t in block}
        compiled: list[tuple[str, str, CompiledVariant]] = []
        for token in block:
            try:
                base = self.dataset.scene(token)
            except UserError as exc:
                out[token]["*"] = {"refused": f"the sample cannot be extracted: {exc}"}
                continue
            kept = 0
            for vid, variant in chosen_variants(self.spec, token, self.args.variants_per_sample):
                if self.args.variants_per_sample and kept >= self.args.variants_per_sample:
                    break
                refusal = None
                try:
                    c = compile_on(variant, base, self.dataset)
                except ScenarioError as exc:
                    errors = [p for p in exc.problems if p.severity == "error"] or exc.problems
                    refusal = f"does not compile: {errors[0].message}"
                else:
                    refusal = self._label_refusal(c)
                if refusal:
                    out[token][vid] = {"refused": refusal}
                    continue
                compiled.append((token, vid, c))
                kept += 1
        truths = ground_truths([c for _, _, c in compiled], {self.root: self.bundle}, {self.root: self.resim})
        for (token, vid, c), truth in zip(compiled, truths, strict=True):
            if truth.source != SIMULATED:
                out[token][vid] = {"refused": f"no simulated future: {truth.reason}"}
                continue
            futures = {k: v.round(3).tolist() for k, v in (truth.agent_futures or {}).items()}
            out[token][vid] = {"scene": labelled(c.scene, truth.future).to_json(), "agent_futures": futures}
        fields = {
            (token, vid): labelled_fields(item)
            for token, variants in out.items()
            for vid, item in variants.items()
            if "scene" in item
        }
        return LabelledBlock(out, fields)

    def _label_refusal(self, c: CompiledVariant) -> str | None:
        if c.graph_provenance:
            return (
                "graph-level edits change what the model sees, not the world: perception errors belong "
                "in the training config's augment: section"
            )
        p = plan(c, self.bundle)
        if p.source != SIMULATED:
            return f"no simulated future: {p.reason}"
        return None

    def close(self) -> None:
        """Stop the worker's re-simulator."""
        self.resim.close()


@dataclass(frozen=True)
class LabelledBlock:
    """What a worker made of a block of samples: entries {token: {variant id: {"scene": labelled Scene JSON,
    "agent_futures": {instance token: [12, 2]}} or {"refused": reason}}}, and the graph fields
    (`labelled_fields`) of every labelled variant by (token, variant id), so the parent packs without
    building them again."""

    entries: dict[str, dict[str, dict]]
    fields: dict[tuple[str, str], dict[str, tuple[np.ndarray, int]]]


def labelled_fields(item: dict) -> dict[str, tuple[np.ndarray, int]]:
    """The packed graph fields of an entry's labelled variant, from its JSON as the entry file holds it."""
    scene = Scene.from_json(item["scene"])
    futures = {k: np.asarray(v, dtype=np.float64) for k, v in item["agent_futures"].items()}
    return graph_fields_with(scene, futures)


def labelled(scene: Scene, future: np.ndarray) -> Scene:
    """`scene` with the focal future [12, 2] (metres, agent frame) as its label and the ground-truth
    traversal recomputed along it."""
    focal = replace(scene.focal, future=np.asarray(future, dtype=np.float64))
    traversal = ground_truth_traversal(scene.lanes, focal.future, scene.extent)
    return replace(scene, focal=focal, traversal=traversal)


def data_key(spec: StudySpec, nusc: NuScenes, variants_per_sample: int) -> tuple[str, dict]:
    """(short hash, the inputs it hashes) of a run's output."""
    inputs = {
        "study": spec.settings,
        "dataroot": str(Path(nusc.dataroot).resolve()),
        "version": nusc.version,
        "tables": dataset_fingerprint(nusc),
        "variants_per_sample": variants_per_sample,
        "code_version": CODE_VERSION,
    }
    blob = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16], inputs


def _entry(directory: Path, token: str) -> Path:
    return directory / "entries" / f"{token}{ENTRY_SUFFIX}"


def _write_entry(path: Path, payload: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with (
        open(tmp, "wb") as raw,
        gzip.GzipFile(fileobj=raw, mode="wb", mtime=0, compresslevel=ENTRY_COMPRESSION) as f,
    ):
        f.write(json.dumps(payload, sort_keys=True).encode())
    os.replace(tmp, path)


def _read_entry(path: Path) -> dict | None:
    """An entry's payload, or None when it is absent or damaged (then the sample is done again)."""
    try:
        with gzip.open(path, "rt") as f:
            payload = json.load(f)
    except (OSError, EOFError, ValueError):
        return None
    return payload if isinstance(payload, dict) else None


def _check_inputs(spec: StudySpec, dataset: Dataset) -> None:
    split = spec.samples.split
    if split in MEASURED_SPLITS:
        raise UserError(
            f"{spec.file}: samples.split is {split}: counterfactual training data is never built "
            f"from {', '.join(MEASURED_SPLITS)} (the lab measures on them); use train or mini_train"
        )
    if is_demo_dataroot(dataset.nusc.dataroot):
        raise UserError(
            f"{spec.file}: {dataset.nusc.dataroot} is the demo dataroot: counterfactual training data is never "
            "made from it (the lab measures on it); use a town made by `xhgp synth`"
        )
    if open_bundle(dataset.nusc.dataroot) is None:
        raise UserError(
            f"{dataset.nusc.dataroot} has no re-simulation folder (xhgp-resim/): counterfactual "
            "training data needs a town built by `xhgp synth`"
        )


def _prepare(directory: Path, inputs: dict) -> None:
    manifest = directory / "manifest.json"
    if manifest.is_file():
        try:
            held = json.loads(manifest.read_text())
        except ValueError:
            held = None
        if held is not None and held.get("inputs") != json.loads(json.dumps(inputs, default=str)):
            raise UserError(
                f"{directory} holds counterfactual data made from other inputs (another study file, "
                "dataset or code version): choose another --out, or delete the folder"
            )
    (directory / "entries").mkdir(parents=True, exist_ok=True)
    manifest.write_text(json.dumps({"inputs": inputs}, indent=1, sort_keys=True, default=str) + "\n")


def build_training_data(
    path: str | Path | Sequence[str | Path],
    out: Path | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    variants_per_sample: int = 0,
    progress: bool = True,
    block: int = BLOCK_SAMPLES,
) -> CounterfactualData:
    """Make (or resume) the counterfactual training samples of a study file, or of the failure files (or
    output folders) of `xhgp cf search`; returns what the folder holds."""
    start = time.perf_counter()
    paths = [path] if isinstance(path, str | Path) else list(path)
    provider = SceneProvider()
    spec = training_spec(paths, provider)
    if spec.source is not None:  # a study file: its dataroot, split and tokens located in it
        check_study(spec, provider)
    dataset = provider.dataset(spec.dataroot, spec.version)
    _check_inputs(spec, dataset)
    key, inputs = data_key(spec, dataset.nusc, variants_per_sample)
    directory = Path(out) if out is not None else cache_root() / "counterfactuals" / f"{spec.name}-{key}"
    directory.mkdir(parents=True, exist_ok=True)
    with FolderLock(directory):
        _prepare(directory, inputs)
        tokens = select_samples(spec, provider)
        todo = [t for t in tokens if _read_entry(_entry(directory, t)) is None]
        todo.sort(key=lambda t: sample_step(dataset.nusc, t.split("_")[1]))  # one replay runs forward
        blocks = [tuple(todo[i : i + block]) for i in range(0, len(todo), block)]
        branches = max(1, usable_cores() // max(1, workers)) if executor == "local" else 1
        args = DataArgs(tuple(str(Path(p).resolve()) for p in paths), variants_per_sample, branches=branches)
        runner = make_executor(executor, workers, address)
        with tqdm(total=len(todo), desc="counterfactual samples", unit="sample", disable=not progress) as bar:
            known: dict[tuple[str, str], dict] = {}
            for result in runner.run(args, blocks, worker=CounterfactualWorker):
                for token, payload in result.entries.items():
                    _write_entry(_entry(directory, token), payload)
                known.update(result.fields)
                bar.update(len(result.entries))
        return _pack(directory, spec, tokens, len(todo), time.perf_counter() - start, progress, known)


def _pack(
    directory: Path,
    spec: StudySpec,
    tokens: list[str],
    evaluated: int,
    seconds: float,
    progress: bool,
    known: dict[tuple[str, str], dict] | None = None,
) -> CounterfactualData:
    """Write packed.pt and summary.json from the entries; `known`: graph fields the workers built this run
    (the rest, from an earlier run, are built here from their entries: the same numbers)."""
    known = known or {}
    made: Counter = Counter()
    refused: dict[str, Counter] = {}
    names, graphs = [], []
    for token in tqdm(tokens, desc="pack", unit="sample", disable=not progress, leave=False):
        payload = _read_entry(_entry(directory, token))
        if payload is None:
            raise UserError(f"{_entry(directory, token)} cannot be read after it was written: run again")
        for vid, item in sorted(payload.items()):
            if "scene" in item:
                fields = known.get((token, vid)) or labelled_fields(item)
                graphs.append(field_tensors(fields))
                names.append(f"{vid}{SEPARATOR}{token}")
                made[vid] += 1
            else:
                refused.setdefault(vid, Counter())[_reason(item["refused"])] += 1
    if not graphs:
        raise UserError(
            f"{spec.file}: no variant gave a counterfactual training sample on {len(tokens)} "
            f"samples; refusals: {_refusal_lines(refused) or 'none'}"
        )
    packed = directory / "packed.pt"
    pack_fields(
        packed,
        names,
        graphs,
        study=spec.name,
        split=spec.samples.split,
        dataroot=str(Path(spec.dataroot or "").resolve()) if spec.dataroot else "",
    )
    result = CounterfactualData(
        directory,
        len(tokens),
        evaluated,
        dict(sorted(made.items())),
        {v: dict(c.most_common()) for v, c in sorted(refused.items())},
        seconds,
        packed,
    )
    summary = {
        "samples": result.samples,
        "evaluated_this_run": evaluated,
        "made": result.made,
        "total": result.total,
        "refused": result.refused,
        "seconds_this_run": round(seconds, 1),
    }
    (directory / "summary.json").write_text(strict_dumps(with_reasons(summary), indent=1) + "\n")
    return result


def _refusal_lines(refused: dict[str, Counter]) -> str:
    return "; ".join(f"{vid}: {n} x {why}" for vid, c in refused.items() for why, n in c.most_common(2))


def by_edit(counts: dict[str, int]) -> dict[str, int]:
    """Per-variant counts summed per scenario (the edit kind: `stopped_ahead/3cd0...` -> `stopped_ahead`)."""
    out: Counter = Counter()
    for vid, n in counts.items():
        out[vid.split("/")[0]] += n
    return dict(sorted(out.items()))


def summary_markdown(result: CounterfactualData) -> str:
    """What a run made and refused, per scenario (edit kind), as a Markdown table."""
    out = [
        f"{result.total} counterfactual training samples from {result.samples} factual samples "
        f"({result.evaluated} done by this run, {result.seconds:.0f} s) in {result.directory}",
        "",
        "| edit | made | refused | most common refusals |",
        "|---|---|---|---|",
    ]
    reasons: dict[str, Counter] = {}
    for vid, counts in result.refused.items():
        reasons.setdefault(vid.split("/")[0], Counter()).update(counts)
    made = by_edit(result.made)
    for edit in sorted(set(made) | set(reasons)):
        why = reasons.get(edit, Counter())
        top = "; ".join(f"{n} x {text}" for text, n in why.most_common(2)) or "-"
        out.append(f"| {edit} | {made.get(edit, 0)} | {sum(why.values())} | {top} |")
    return "\n".join(out) + "\n"
