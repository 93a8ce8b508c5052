"""A search as one call, what `xhgp cf search` runs: each predictor's search (find or boundary) with the
same Runner as `xhgp cf run`, then the report, the figure and the failure files, under the output folder's
lock."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from dsl.compiler import SceneProvider
from runner.defaults import DEFAULT_NOISE_SEEDS
from runner.output_folder import FolderLock
from runner.search import SAMPLERS
from runner.search.report import SearchSettings, write_search_report
from runner.search.search import SearchFile, SearchOutcome, boundary, find
from runner.single.run import Runner
from xhgp.errors import UserError
from xhgp.inference.true_future import TRUE_FUTURE_SPEC


@dataclass(frozen=True)
class SearchRun:
    """A finished search: the file, what was asked, each predictor's outcome, the report files written and
    each predictor's failure files."""

    file: SearchFile
    settings: SearchSettings
    outcomes: list[SearchOutcome]
    written: dict[str, Path]
    failures: dict[str, list[Path]]


@dataclass(frozen=True)
class SearchRequest:
    """What to search for: with `boundary_axis`, where along it the objective's sign flips (to `tolerance`,
    in its units); else `budget` evaluations proposed by `sampler` (seeded by `seed`), `batch` run together.
    `objective`: an expectation's name (default: the smallest margin of the file's plain expectations)."""

    budget: int = 24
    sampler: str = "tpe"
    seed: int = 0
    objective: str | None = None
    boundary_axis: str | None = None
    tolerance: float = 1.0
    batch: int = 8


DEFAULT_REQUEST = SearchRequest()


def check_true_future(predictors: Sequence[str], resimulate: bool) -> None:
    """`--predictor true-future` without re-simulation would give every evaluation an error: refused first."""
    if not resimulate and TRUE_FUTURE_SPEC in [str(p).strip() for p in predictors]:
        raise UserError(f"--predictor {TRUE_FUTURE_SPEC} needs re-simulation: drop --no-resim")


def search_file(
    path: str | Path,
    out: Path,
    predictors: list[str] | None = None,
    request: SearchRequest = DEFAULT_REQUEST,
    noise_seeds: int = DEFAULT_NOISE_SEEDS,
    provider: SceneProvider | None = None,
    resimulate: bool = True,
    figures: bool = True,
    progress: bool = True,
    runner: Runner | None = None,
) -> SearchRun:
    """Search the scenario file at `path` with each predictor SPEC (default: the shipped checkpoint) and
    write the report into `out`; resumes what `out/search.sqlite` holds. `runner`: one built already (its
    predictors, noise seeds and re-simulation then stand for `predictors`, `noise_seeds` and `resimulate`;
    it is left open), as a study's worker keeps one across samples."""
    from tqdm import tqdm

    from xhgp.inference.predictor import info_of

    r = request
    file = SearchFile(Path(path), r.objective)
    if r.budget < 1 or r.batch < 1:
        raise ValueError("budget and batch must be at least 1")
    if r.sampler not in SAMPLERS:
        raise ValueError(f"sampler {r.sampler!r}: one of {', '.join(SAMPLERS)}")
    axis = file.axis_to_bisect(r.boundary_axis, r.tolerance) if r.boundary_axis else None
    check_true_future(predictors if runner is None else [], resimulate if runner is None else True)
    settings = SearchSettings(
        "boundary" if r.boundary_axis else "find",
        None if r.boundary_axis else r.sampler,
        None if r.boundary_axis else r.budget,
        r.seed,
        r.objective,
        r.boundary_axis,
        r.tolerance if r.boundary_axis else None,
    )
    out = Path(out)
    outcomes = []
    with FolderLock(out, "cf search"):
        own = runner is None
        if runner is None:
            runner = Runner.from_specs(
                list(predictors or []),
                provider=provider or SceneProvider(),
                noise_seeds=noise_seeds,
                resimulate=resimulate,
            )
        try:
            for predictor in runner.predictors:
                one = Runner(  # keep_going: a variant that cannot be compiled is an evaluation with its error
                    (predictor,),
                    provider=runner.provider,
                    noise_seeds=runner.noise_seeds,
                    resimulate=runner.resimulate,
                    keep_going=True,
                    resimulators=runner.resimulators,  # one replay worker per town, closed with `runner`
                )
                info = info_of(predictor)
                name = info.name
                if axis is not None:
                    outcomes.append(boundary(file, one.run, name, out, axis, r.tolerance, info.identity))
                    continue
                with tqdm(total=r.budget, desc=f"search {name}", unit="eval", disable=not progress) as bar:
                    outcomes.append(
                        find(
                            file,
                            one.run,
                            name,
                            out,
                            r.budget,
                            r.sampler,
                            r.seed,
                            r.batch,
                            lambda done, _total, bar=bar: bar.update(done - bar.n),
                            info.identity,
                        )
                    )
        finally:
            if own:
                runner.close()
        written, failures = write_search_report(file, settings, outcomes, out, figures)
    return SearchRun(file, settings, outcomes, written, failures)
