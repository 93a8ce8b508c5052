"""`run_study`: a study file -> every (sample, variant) evaluated into the result store -> tables, a figure
and a report (the Python API under `xhgp cf study`).

The driver selects the samples (devkit calls only, no extraction), skips every sample whose rows the store
already holds for this study key, hands the rest to an executor, and writes each batch of finished samples
in one transaction. Killed at any moment, it resumes where the store stands; run again when finished, it
does no work; with another checkpoint or setting it starts a new study key.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dsl.study_file import StudySpec, load_study
from runner.output_folder import FolderLock
from runner.results import RunStatus
from runner.studies.aggregate import FACTUAL, VariantStats, aggregate
from runner.studies.executors import make_executor
from runner.studies.preflight import check_study
from runner.studies.store import ResultRow, ResultStore, StoreIntegrity
from runner.studies.worker import WorkerArgs
from xhgp.data.provider import SceneProvider
from xhgp.errors import UserError
from xhgp.inference.predictor import PredictorInfo, info_of
from xhgp.inference.predictor_spec import check_distinct_names, load_predictor
from xhgp.model.checkpoint import resolve_checkpoint
from xhgp.seeds import derived_seed

# Bump when what a worker computes for a (sample, variant) changes; 2: a moving inserted vehicle keeps its
# declared speed as its top speed in re-simulation.
STUDY_CODE_VERSION = 2
WRITE_EVERY_S = 5.0  # the pending rows go to the store at least this often, whatever `commit_every` says
WRITE_EVERY_SAMPLES = 16
SAMPLES_PER_ITEM = 4  # samples a worker predicts together: 4 x 9 predictions fill a batch of 32


@dataclass(frozen=True, eq=False)
class StudyResult:
    """A study's state after a run: what was evaluated now and before, its rows and their aggregates."""

    spec: StudySpec
    key: str
    store: Path
    tokens: tuple[str, ...]
    evaluated: int  # samples evaluated by this run
    reused: int  # samples the store already held
    rows: tuple[ResultRow, ...]
    factual: VariantStats
    variants: tuple[VariantStats, ...]
    seconds: float
    integrity: StoreIntegrity  # what the store found damaged and had recomputed (empty when all was well)
    predictor: PredictorInfo  # what predicted (its identity is part of `key`)
    predictor_spec: str  # the SPEC it was loaded from (a checkpoint file's absolute path)

    @property
    def failed_rows(self) -> list[ResultRow]:
        """The rows whose variant failed to compile, predict or score (status failed, with the message)."""
        return [r for r in self.rows if r.status != RunStatus.OK]


def select_samples(spec: StudySpec, provider: SceneProvider) -> list[str]:
    """The study's tokens: the split, then its filters, then every N-th, then the limit (devkit calls only)."""
    dataset = provider.dataset(spec.dataroot, spec.version)
    s = spec.samples
    tokens = list(dataset.splits.get(s.split, []))
    if not tokens:
        raise UserError(f"split {s.split} of {dataset.nusc.dataroot} has no prediction tokens")
    if s.tokens:
        unknown = sorted(set(s.tokens) - set(tokens))
        if unknown:
            raise UserError(
                f"{spec.file}: samples.tokens has {len(unknown)} token(s) not in split {s.split}, "
                f"e.g. {unknown[0]}"
            )
        tokens = [t for t in tokens if t in set(s.tokens)]
    if s.category or s.min_speed is not None or s.max_speed is not None or s.situation:
        helper = dataset.extractor.helper
        kept = []
        for token in tokens:
            instance, sample = token.split("_")
            category = helper.get_sample_annotation(instance, sample)["category_name"]
            speed = float(np.nan_to_num(helper.get_velocity_for_agent(instance, sample)))
            future = helper.get_future_for_agent(instance, sample, 6, in_agent_frame=True)
            if s.accepts(category, speed, future):
                kept.append(token)
        tokens = kept
    tokens = tokens[:: s.every]
    return tokens[: s.limit] if s.limit else tokens


def run_study(
    path: str | Path,
    out: Path | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    commit_every: int = WRITE_EVERY_SAMPLES,
    predictors: list[str] | None = None,
) -> StudyResult:
    """Run (or resume) a study with one predictor (the study file's checkpoint by default); see
    `run_study_all`."""
    if predictors and len(predictors) > 1:
        raise UserError(f"{len(predictors)} predictors: use run_study_all")
    return run_study_all(path, out, workers, executor, address, progress, commit_every, predictors)[0]


def run_study_all(
    path: str | Path,
    out: Path | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    commit_every: int = WRITE_EVERY_SAMPLES,
    predictors: list[str] | None = None,
) -> tuple[StudyResult, ...]:
    """Run (or resume) a study with each predictor (`--predictor` SPECs; default: the study file's
    checkpoint, else the shipped one); one `StudyResult` per predictor, in order. Each predictor has its own
    study key (its identity is part of it) in one store; every sample is compiled once for all of them.
    `commit_every` samples' rows go to the store in one transaction (sooner when WRITE_EVERY_S pass).
    Another process working in `out` is waited for (`FolderLock`), and what it stored is reused. Damaged
    rows in the store are dropped and computed again (`StudyResult.integrity`)."""
    start = time.perf_counter()
    spec = load_study(path)
    provider = SceneProvider()
    check_study(spec, provider)
    out = Path(out) if out is not None else Path("outputs/studies") / spec.name
    specs = _predictor_specs(spec, predictors)
    loaded = [load_predictor(p, spec.samples_per_prediction) for p in specs]
    check_distinct_names(loaded)
    keys = [spec.settings_key(p.identity, STUDY_CODE_VERSION) for p in loaded]
    tokens = select_samples(spec, provider)
    if not tokens:
        raise UserError(f"{spec.file}: no sample of split {spec.samples.split} passes the study's filters")
    with FolderLock(out, f"cf study {spec.name}"):  # checks first that `out` can take files
        store = ResultStore(out / "results.sqlite")
        try:
            rows, todo = _evaluate(
                spec,
                store,
                keys,
                [info_of(p) for p in loaded],
                tokens,
                specs,
                executor,
                workers,
                address,
                progress,
                commit_every,
            )
        finally:
            store.close()
    seed = bootstrap_seed(spec)
    variant_ids = [vid for vid, _ in spec.variants]
    results = []
    for predictor, key, mine, computed in zip(loaded, keys, rows, todo, strict=True):
        factual, stats = aggregate(mine, variant_ids, spec.aggregates, spec.resamples, spec.confidence, seed)
        results.append(
            StudyResult(
                spec,
                key,
                out / "results.sqlite",
                tuple(tokens),
                len(computed),
                len(tokens) - len(computed),
                tuple(mine),
                factual,
                tuple(stats),
                time.perf_counter() - start,
                store.integrity,
                info_of(predictor),
                specs[len(results)],
            )
        )
    return tuple(results)


def _predictor_specs(spec: StudySpec, predictors: list[str] | None) -> list[str]:
    """SPECs with checkpoint files as absolute paths (workers may run elsewhere); default: the file's
    checkpoint, else the shipped one."""
    if not predictors:
        checkpoint = resolve_checkpoint(Path(spec.checkpoint) if spec.checkpoint else None)
        if not checkpoint.is_file():
            raise UserError(f"{spec.file}: checkpoint {checkpoint} not found")
        return [str(checkpoint)]
    return [str(Path(p).resolve()) if Path(p).is_file() else p for p in predictors]


def _evaluate(
    spec: StudySpec,
    store: ResultStore,
    keys: list[str],
    predictors: list[PredictorInfo],
    tokens: list[str],
    specs: list[str],
    executor: str,
    workers: int,
    address: str | None,
    progress: bool,
    commit_every: int,
) -> tuple[list[list[ResultRow]], list[list[str]]]:
    """Every (sample, variant) row the store lacks, per predictor, computed and written; returns (each
    predictor's rows, the samples computed now for each). Each key is registered with its settings and the
    predictor behind it (name, kind, identity), so the store alone says whose rows it holds."""
    variant_ids = [vid for vid, _ in spec.variants]
    wanted = set(tokens)
    missing: dict[str, list[int]] = {}
    todo: list[list[str]] = []
    for i, key in enumerate(keys):
        p = predictors[i]
        store.register(
            key,
            spec.name,
            {**spec.settings, "predictor": {"name": p.name, "kind": p.kind, "identity": p.identity}},
        )
        store.verify(key)
        done = store.done_samples(key, [FACTUAL, *variant_ids], wanted) & wanted
        todo.append([t for t in tokens if t not in done])
        for t in todo[-1]:
            missing.setdefault(t, []).append(i)
    items = _blocks(
        [(t, tuple(missing[t])) for t in tokens if t in missing], min(SAMPLES_PER_ITEM, commit_every)
    )
    runner = make_executor(executor, workers, address)
    bar = tqdm(
        total=len(tokens),
        initial=len(tokens) - len(missing),  # the samples the store already holds (items are blocks of them)
        desc=f"study {spec.name}",
        unit="sample",
        disable=not progress,
    )
    pending: dict[str, list[ResultRow]] = {k: [] for k in keys}
    failed = 0
    last_write = time.perf_counter()
    args = WorkerArgs(str(Path(spec.file).resolve()), tuple(specs))
    for per_predictor in runner.run(args, items):  # in the order samples finish
        for i, rows in per_predictor:
            pending[keys[i]] += rows
            failed += sum(r.status != RunStatus.OK for r in rows)
        bar.update(len({r.sample for _, rows in per_predictor for r in rows}))
        bar.set_postfix(failed=failed)
        waiting = sum(len(v) for v in pending.values())
        if (
            waiting >= commit_every * (1 + len(variant_ids)) * len(keys)
            or time.perf_counter() - last_write > WRITE_EVERY_S
        ):
            for key, rows in pending.items():
                store.write(key, rows)
            pending, last_write = {k: [] for k in keys}, time.perf_counter()
    for key, rows in pending.items():
        store.write(key, rows)
    bar.close()
    known = {FACTUAL, *variant_ids}
    return [[r for r in store.rows(key) if r.sample in wanted and r.variant in known] for key in keys], todo


def _blocks(
    items: list[tuple[str, tuple[int, ...]]], size: int
) -> list[tuple[tuple[str, ...], tuple[int, ...]]]:
    """Consecutive samples that need the same predictors, `size` at a time: one work item, whose factual
    samples and variants a worker predicts in one call (a prediction does not depend on its batch); never
    more than a transaction's samples, so `commit_every` still sets the rows of each."""
    blocks: list[tuple[list[str], tuple[int, ...]]] = []
    for token, wanted in items:
        if blocks and blocks[-1][1] == wanted and len(blocks[-1][0]) < size:
            blocks[-1][0].append(token)
        else:
            blocks.append(([token], wanted))
    return [(tuple(tokens), wanted) for tokens, wanted in blocks]


def bootstrap_seed(spec: StudySpec) -> int:
    """The seed of a study's bootstrap resampling: its name, so a study's intervals are the same every run."""
    return derived_seed("bootstrap", spec.name)


def variant_labels(spec: StudySpec) -> dict[str, tuple[str, str, dict]]:
    """{study variant id: (scenario name, variant label, parameters)}."""
    return {f"{s.name}/{v.id}": (s.name, v.label, v.params) for s in spec.scenarios for v in s.variants}


def most_affected(result: StudyResult, metric: str, count: int) -> list[tuple[str, str, float]]:
    """The (sample, variant, change of `metric`) pairs with the largest absolute change, largest first."""
    factual = {
        r.sample: getattr(r, metric) for r in result.rows if r.variant == FACTUAL and r.status == RunStatus.OK
    }
    changes = []
    for r in result.rows:
        value = getattr(r, metric)
        if (
            r.variant != FACTUAL
            and r.status == RunStatus.OK
            and value is not None
            and factual.get(r.sample) is not None
        ):
            changes.append((r.sample, r.variant, float(value - factual[r.sample])))
    return sorted(changes, key=lambda c: (-abs(c[2]), c[0], c[1]))[:count]
