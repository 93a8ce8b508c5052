"""`xhgp cf search FILE`: find the variants of a scenario file that violate its expectations, or where along
one parameter the outcome flips.

The file's sweep axes are the search space (`space.py`); each evaluation is a variant of the file with the
parameters fixed, run by the same `Runner` as `xhgp cf run` (factual and counterfactual predicted with the
same per-sample streams, noise seeds, re-simulation). The objective is the smallest margin
(`margin.py`, in units of the noise floor) over the file's plain expectations, or the one named by
`objective`; expectations declared as known failures of the predictor do not count.

*find*: optuna's samplers (TPE, CMA-ES, random, grid) propose the parameters, `batch` at a time; the
evaluations of a batch are one file (a zip sweep), so their factual prediction is shared. Trials live in
an optuna RDB store in the output folder (`search.sqlite`), so a killed search resumes where it stopped.
*boundary*: bisection along one axis (the others held at their middle) until the interval where the
objective's sign flips is narrower than `tolerance`.

Every evaluated batch file and every failure is a scenario file without a sweep (`params:` holds the
values) that `xhgp cf run` runs to the same numbers.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from dsl.compose import load_document
from dsl.expectations import Expectation, parse_expectations
from runner.results import ExpectationStatus, RunResult, VariantResult
from runner.search.margin import in_noise_units, margin
from runner.search.space import Axis, search_space
from xhgp.atomic_files import write_atomic
from xhgp.errors import UserError
from xhgp.problems import ScenarioError

if TYPE_CHECKING:
    import optuna

COUNTED = (ExpectationStatus.PASSED, ExpectationStatus.FAILED)
SPLIT_POINTS = (
    0.5,
    0.375,
    0.625,
)  # where bisection splits an interval, in order of preference  # plain expectations, not declared failures


@dataclass(frozen=True)
class Evaluation:
    """One evaluated point: its parameters, the objective's margin (None: not measured), which expectation
    gave it, whether that margin is in noise floors (else in the quantity's units: its noise floor was 0),
    and every counted expectation's status and margin."""

    params: dict
    margin: float | None
    deciding: str | None
    statuses: dict[str, str]
    margins: dict[str, float | None]
    variant: str  # the variant id: the same as `xhgp cf run` gives the failure file's variant
    error: str | None = None
    in_noise_floors: bool = True

    @property
    def unit(self) -> str:
        return "noise floors" if self.in_noise_floors else "the quantity's units"

    @property
    def failed(self) -> bool:
        return self.margin is not None and self.margin < 0


@dataclass
class SearchOutcome:
    """A finished search for one predictor: every evaluation in order, and for `boundary` the interval
    [low, high] of the axis where the objective's sign flips (None when it does not flip in the bounds)."""

    predictor: str
    evaluations: list[Evaluation] = field(default_factory=list)
    boundary: tuple[float, float] | None = None
    boundary_axis: str | None = None

    @property
    def failures(self) -> list[Evaluation]:
        """Failing evaluations, smallest margin first."""
        return sorted((e for e in self.evaluations if e.failed), key=lambda e: e.margin)


class SearchFile:
    """A scenario file prepared for searching: its document, axes, expectations and the writing of variant
    files with fixed parameters."""

    def __init__(self, path: Path, objective: str | None) -> None:
        self.path = Path(path)
        self.source = load_document(self.path)
        self.axes = search_space(self.source)
        expectations, problems = parse_expectations(self.source)
        if problems:
            raise ScenarioError(problems)
        self.expectations: dict[str, Expectation] = {e.name: e for e in expectations}
        if objective is not None and objective not in self.expectations:
            names = ", ".join(repr(n) for n in self.expectations) or "none"
            raise UserError(
                f"--objective {objective!r}: {self.path} has no such expectation (it has {names})"
            )
        if not self.expectations:
            raise ScenarioError(
                [self.source.problem((), "nothing to falsify: the file has no expectation (`expect:`)")]
            )
        self.objective = objective

    def axis_to_bisect(self, name: str, tolerance: float) -> Axis:
        """The numeric axis `name`, for a boundary to within `tolerance` (> 0) of its units."""
        axes = {a.name: a for a in self.axes}
        if name not in axes:
            raise UserError(f"--boundary {name!r}: not a sweep parameter of {self.path} ({', '.join(axes)})")
        if axes[name].kind != "float":
            raise UserError(f"--boundary {name!r}: a list of values has no boundary to bisect")
        if not tolerance > 0:
            raise UserError(f"--tolerance {tolerance}: give a positive width")
        return axes[name]

    def document(self, rows: Sequence[dict]) -> dict:
        """The file's document with each row of parameters one variant (no sweep left with one row)."""
        data = copy.deepcopy(self.source.data)
        for key in ("sweep", "sweep_mode", "search"):
            data.pop(key, None)
        scene = data.get("scene") or {}
        if scene.get("dataroot") and not Path(scene["dataroot"]).is_absolute():
            scene["dataroot"] = str((self.path.parent / scene["dataroot"]).resolve())
        names = [a.name for a in self.axes]
        if len(rows) == 1:
            data["params"] = {**data.get("params", {}), **{n: rows[0][n] for n in names}}
        else:
            data["sweep"] = {n: [row[n] for row in rows] for n in names}
            data["sweep_mode"] = "zip"
        return data

    def write(self, rows: Sequence[dict], path: Path, note: str = "") -> Path:
        header = f"# {note}\n" if note else ""
        text = header + yaml.safe_dump(self.document(rows), sort_keys=False, allow_unicode=True)
        write_atomic(path, text)
        return path

    def evaluation(self, params: dict, variant: VariantResult) -> Evaluation:
        """The objective's margin of one variant's result (the smallest over the counted expectations)."""
        statuses, margins, scored, scaled = {}, {}, [], {}
        for result in variant.expectations:
            if result.status not in COUNTED or result.name not in self.expectations:
                continue
            if self.objective is not None and result.name != self.objective:
                continue
            m, scaled[result.name] = in_noise_units(margin(self.expectations[result.name], result), result)
            statuses[result.name], margins[result.name] = str(result.status), m
            if m is not None:
                scored.append((m, result.name))
        best = min(scored) if scored else (None, None)
        return Evaluation(
            params, best[0], best[1], statuses, margins, variant.id, variant.error, scaled.get(best[1], True)
        )


def _key(*parts: object) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _distribution(axis: Axis):
    import optuna

    if axis.kind == "choice":
        return optuna.distributions.CategoricalDistribution(list(axis.choices))
    return optuna.distributions.FloatDistribution(axis.low, axis.high, step=axis.step)


def _sampler(name: str, axes: list[Axis], seed: int, budget: int):
    import optuna

    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(8, max(2, budget // 3)))
    if name == "cmaes":
        if any(a.kind == "choice" for a in axes):
            raise UserError("--sampler cmaes searches numbers only: this file has a list axis (use tpe)")
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=seed)  # random, and grid's evaluations after its points


def grid_points(axes: list[Axis], budget: int) -> list[dict]:
    """At most `budget` points of a regular grid over the axes (the same count on each numeric axis; a range
    or a list on its own values, thinned evenly where they are more)."""
    per_axis = max(1, int(budget ** (1 / len(axes)) + 1e-9))
    values = []
    for a in axes:
        own = a.grid(per_axis)
        if len(own) > per_axis:
            own = [own[round(k * (len(own) - 1) / max(per_axis - 1, 1))] for k in range(per_axis)]
        values.append(own)
    return [dict(zip([a.name for a in axes], combo, strict=True)) for combo in itertools.product(*values)][
        :budget
    ]


def _run_rows(run: Callable[[Path], RunResult], file: SearchFile, rows: list[dict], path: Path) -> list:
    """The variant results of `rows`, in order, run as one file written at `path`."""
    file.write(rows, path, "evaluations of xhgp cf search (one variant per row of parameters)")
    result = run(path)
    by_params = {_row_key(_axis_values(file, v.params)): v for v in result.variants}
    return [by_params[_row_key(_axis_values(file, r))] for r in rows]


def _axis_values(file: SearchFile, params: dict) -> dict:
    return {a.name: params[a.name] for a in file.axes}


def find(
    file: SearchFile,
    run: Callable[[Path], RunResult],
    predictor: str,
    out: Path,
    budget: int,
    sampler: str = "tpe",
    seed: int = 0,
    batch: int = 8,
    progress: Callable[[int, int], None] | None = None,
    identity: str = "",
) -> SearchOutcome:
    """`budget` evaluations proposed by `sampler` (resumed from `out/search.sqlite`), smallest margin sought.
    The store keys the search by the file's document, the objective, the predictor (`identity`: its
    weights), the sampler, seed and budget: a changed file or model starts afresh."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{(out / 'search.sqlite').resolve()}")
    name = _key("find", file.source.data, file.objective, predictor, identity, sampler, seed, budget)
    study = optuna.create_study(
        study_name=name,
        storage=storage,
        sampler=_sampler(sampler, file.axes, seed, budget),
        direction="minimize",
        load_if_exists=True,
    )
    if sampler == "grid" and not study.get_trials(deepcopy=False):
        for point in grid_points(file.axes, budget):  # optuna's grid sampler cannot run through ask/tell
            study.enqueue_trial(point)
    for trial in study.get_trials(states=(optuna.trial.TrialState.RUNNING,)):
        storage.set_trial_state_values(trial._trial_id, optuna.trial.TrialState.FAIL)  # killed mid-batch
    distributions = {a.name: _distribution(a) for a in file.axes}
    seen = {_row_key(t.params): t.user_attrs["evaluation"] for t in _complete(study)}
    while (done := len(_complete(study))) < budget:
        trials = [study.ask(distributions) for _ in range(min(batch, budget - done))]
        rows = [dict(t.params) for t in trials]
        fresh = list({_row_key(r): r for r in rows if _row_key(r) not in seen}.values())
        if fresh:  # a point proposed again (a small discrete space) is told its earlier value, not re-run
            results = _run_rows(run, file, fresh, out / "trials" / f"batch-{done:05d}.yaml")
            for row, variant in zip(fresh, results, strict=True):
                seen[_row_key(row)] = asdict(file.evaluation(row, variant))
        for trial, row in zip(trials, rows, strict=True):
            evaluation = seen[_row_key(row)]
            trial.set_user_attr("evaluation", evaluation)
            study.tell(trial, evaluation["margin"] if evaluation["margin"] is not None else math.inf)
        if progress:
            progress(len(_complete(study)), budget)
    outcome = SearchOutcome(predictor)
    for t in sorted(_complete(study), key=lambda t: t.number)[:budget]:
        outcome.evaluations.append(Evaluation(**t.user_attrs["evaluation"]))
    return outcome


def _row_key(params: dict) -> str:
    return json.dumps(params, sort_keys=True, default=str)


def _complete(study: optuna.Study) -> list:
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def boundary(
    file: SearchFile,
    run: Callable[[Path], RunResult],
    predictor: str,
    out: Path,
    axis: Axis,
    tolerance: float,
    identity: str = "",
    held: dict | None = None,
    max_evaluations: int = 32,
) -> SearchOutcome:
    """Bisection along `axis` (`SearchFile.axis_to_bisect`; the other axes at their middle, or `held`) for
    where the objective's margin changes sign, to within `tolerance` in the axis's units. Each step's
    evaluations are kept beside its trial file, keyed like `find`'s store (`identity`: the predictor's
    weights), so a killed bisection resumes without running a step again."""
    base = {a.name: a.middle() for a in file.axes if a.name != axis.name} | dict(held or {})
    outcome = SearchOutcome(predictor, boundary_axis=axis.name)

    def evaluate(values: list[float]) -> list[Evaluation]:
        rows = [{**base, axis.name: v} for v in values]
        path = out / "trials" / f"boundary-{len(outcome.evaluations):05d}.yaml"
        key = _key("boundary", file.source.data, file.objective, predictor, identity, rows)
        found = _kept_evaluations(path, key)
        if found is None:
            found = [
                file.evaluation(r, v) for r, v in zip(rows, _run_rows(run, file, rows, path), strict=True)
            ]
            write_atomic(
                path.with_suffix(".json"), json.dumps({"key": key, "evaluations": [asdict(e) for e in found]})
            )
        outcome.evaluations.extend(found)
        return found

    low, high = axis.low, axis.high
    ends = evaluate([low, high])
    signs = [_sign(e) for e in ends]
    if None in signs or signs[0] == signs[1]:
        return outcome  # no flip within the bounds (or not measured at an end)
    low_sign = signs[0]
    while high - low > tolerance and len(outcome.evaluations) < max_evaluations:
        s = None
        for (
            share
        ) in SPLIT_POINTS:  # the middle; where it is not measured (the edit does not compile), beside it
            point = low + share * (high - low)
            if axis.step is not None:
                point = axis.low + round((point - axis.low) / axis.step) * axis.step
            if point in (low, high):
                continue
            s = _sign(evaluate([point])[0])
            if s is not None:
                break
        if s is None:
            break  # nothing measurable inside: the flip is somewhere in [low, high]
        low, high = (point, high) if s == low_sign else (low, point)
    outcome.boundary = (low, high)
    return outcome


def _kept_evaluations(trial: Path, key: str) -> list[Evaluation] | None:
    """The evaluations kept beside a boundary step's trial file when they were made for `key`, else None."""
    try:
        kept = json.loads(trial.with_suffix(".json").read_text())
        if kept.get("key") == key:
            return [Evaluation(**e) for e in kept["evaluations"]]
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        pass  # absent or damaged: the step runs again
    return None


def _sign(e: Evaluation) -> bool | None:
    return None if e.margin is None else e.margin < 0
