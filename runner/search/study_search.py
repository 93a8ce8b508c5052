"""`xhgp cf search STUDY_FILE`: the search of each scenario of a study file on every sample it selects, on
the study executors, and the distribution of what was found over the samples.

Each (scenario, sample) pair is a single search of its own in `OUT/<scenario>/<token>/`: its scenario file
(`scenario.yaml`, the study's scenario with `scene:` set to the sample), report, failure files and trial
store. Pairs go out over the study executors (local processes, Ray), each worker keeping one Runner (its
predictors loaded once) across its pairs. Every pair is searched again on a rerun, and the stores make that
free: `find` reads its trials from `search.sqlite`, `boundary` its bisection steps from `trials/`, so a
study killed with kill -9 resumes with no evaluation repeated and ends with the table of one never killed.
The driver writes `OUT/report.json`, `report.md` and `boundaries.png` from the pairs' outcomes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from dsl.study_file import StudySpec, load_study, scenario_documents
from runner.defaults import DEFAULT_NOISE_SEEDS
from runner.number_text import significant_text
from runner.output_folder import FolderLock
from runner.search.run_search import DEFAULT_REQUEST, SearchRequest, check_true_future, search_file
from runner.search.space import search_space
from runner.studies.executors import make_executor
from runner.studies.preflight import check_study
from runner.studies.study import select_samples
from xhgp.atomic_files import write_atomic
from xhgp.data.provider import SceneProvider
from xhgp.errors import UserError
from xhgp.finite_json import strict_dumps
from xhgp.problems import ScenarioError

STUDY_REPORT_FORMAT = "xhgp-study-search-1"
SCENARIO_FILE = "scenario.yaml"


@dataclass(frozen=True)
class PairOutcome:
    """What one predictor's search found on one (scenario, sample) pair: `boundary` [low, high] in the
    parameter's units (None: no flip within the bounds, or a find search), the smallest margin (noise floors;
    None: nothing measured) and the failure files, relative to the study's output folder."""

    scenario: str
    token: str
    predictor: str
    evaluations: int
    failures: int
    smallest_margin: float | None
    boundary: tuple[float, float] | None
    failure_files: tuple[str, ...]


@dataclass(frozen=True)
class StudySearchArgs:
    """What a worker process needs (picklable)."""

    out: str
    predictors: tuple[str, ...]
    request: SearchRequest
    noise_seeds: int = DEFAULT_NOISE_SEEDS
    resimulate: bool = True
    threads: int = 0


class StudySearchWorker:
    """Built once per process: one Runner; `evaluate` searches one (scenario, token) pair."""

    def __init__(self, args: StudySearchArgs) -> None:
        import torch

        from runner.single.run import Runner

        if args.threads:
            torch.set_num_threads(args.threads)
        self.args = args
        self.runner = Runner.from_specs(
            list(args.predictors),
            provider=SceneProvider(),
            noise_seeds=args.noise_seeds,
            resimulate=args.resimulate,
        )

    def evaluate(self, pair: tuple[str, str]) -> list[PairOutcome]:
        """Search one (scenario name, sample token) pair into OUT/<scenario>/<token>/; its outcome per
        predictor."""
        scenario, token = pair
        root = Path(self.args.out)
        folder = root / scenario / token
        run = search_file(
            folder / SCENARIO_FILE,
            folder,
            request=self.args.request,
            figures=False,
            progress=False,
            runner=self.runner,
        )
        return [
            PairOutcome(
                scenario,
                token,
                o.predictor,
                len(o.evaluations),
                len(o.failures),
                min((e.margin for e in o.evaluations if e.margin is not None), default=None),
                o.boundary,
                tuple(str(p.relative_to(root)) for p in run.failures[o.predictor]),
            )
            for o in run.outcomes
        ]

    def close(self) -> None:
        """Close the worker's Runner (its re-simulators)."""
        self.runner.close()


@dataclass(frozen=True)
class StudySearchRun:
    """A finished study search: every pair's outcome (sorted by scenario, sample, predictor), the report
    (`study_report_json`) and the files."""

    spec: StudySpec
    request: SearchRequest
    outcomes: list[PairOutcome]
    report: dict
    written: dict[str, Path]


def searched_scenarios(spec: StudySpec) -> list[tuple[str, dict]]:
    """(name, scene-less scenario document) of each scenario of the study with a sweep or a search block; a
    space that cannot be searched (an empty interval) is a located error."""
    found = []
    for name, doc in scenario_documents(spec):
        if "sweep" in doc.data or "search" in doc.data:
            search_space(doc)  # its problems, located
            found.append((name, {k: v for k, v in doc.data.items() if k != "scene"}))
    if not found:
        raise ScenarioError(
            [
                spec.source.problem(
                    ("scenarios",),
                    "nothing to search: no scenario of this study has a sweep or a search: block",
                    hint="give a scenario's searched parameter a range or a distribution (sweep: or search:)",
                )
            ]
        )
    return found


def _check_request(
    scenarios: list[tuple[str, dict]], spec: StudySpec, token: str, request: SearchRequest
) -> None:
    """The objective and the boundary axis asked of each searched scenario, checked before anything is
    written (the single search's own checks, on the scenario as the first sample's pair file)."""
    import tempfile

    from runner.search.search import SearchFile

    with tempfile.TemporaryDirectory(prefix="xhgp-search-check-") as tmp:
        for name, document in scenarios:
            _write_pair_file(Path(tmp) / name, document, spec, token)
            try:
                file = SearchFile(Path(tmp) / name / SCENARIO_FILE, request.objective)
                if request.boundary_axis:
                    file.axis_to_bisect(request.boundary_axis, request.tolerance)
            except UserError as exc:
                raise UserError(f"{spec.file}: scenario {name!r}: {exc}") from None


def _write_pair_file(folder: Path, document: dict, spec: StudySpec, token: str) -> None:
    scene = {"token": token, **({"dataroot": spec.dataroot} if spec.dataroot else {})}
    if spec.version:
        scene["version"] = spec.version
    doc = {**document, "scene": scene}
    if "model_seed" not in doc:
        doc["model_seed"] = spec.model_seed
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    path = folder / SCENARIO_FILE
    if not path.is_file() or path.read_text() != text:
        write_atomic(path, text)


def search_study(
    path: str | Path,
    out: Path,
    predictors: Sequence[str] | None = None,
    request: SearchRequest = DEFAULT_REQUEST,
    noise_seeds: int = DEFAULT_NOISE_SEEDS,
    resimulate: bool = True,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    figures: bool = True,
) -> StudySearchRun:
    """Search every scenario of the study file at `path` that has a search space on every sample it selects,
    with each predictor SPEC (default: the shipped checkpoint); resumes what `out` holds."""
    from tqdm import tqdm

    spec = load_study(path)
    provider = SceneProvider()
    check_study(spec, provider)
    scenarios = searched_scenarios(spec)
    tokens = select_samples(spec, provider)
    _check_request(scenarios, spec, tokens[0], request)
    check_true_future(predictors or [], resimulate)
    out = Path(out)
    with FolderLock(out, "cf search"):
        pairs = []
        for name, document in scenarios:
            for token in tokens:
                _write_pair_file(out / name / token, document, spec, token)
                pairs.append((name, token))
        args = StudySearchArgs(str(out.resolve()), tuple(predictors or ()), request, noise_seeds, resimulate)
        outcomes: list[PairOutcome] = []
        with tqdm(total=len(pairs), desc="search pairs", unit="pair", disable=not progress) as bar:
            for found in make_executor(executor, workers, address).run(args, pairs, worker=StudySearchWorker):
                outcomes += found
                bar.update(1)
        outcomes.sort(key=lambda o: (o.scenario, o.token, o.predictor))
        report = study_report_json(spec, request, outcomes)
        written = {"report": out / "report.json", "markdown": out / "report.md"}
        write_atomic(written["report"], strict_dumps(report, indent=1) + "\n")
        write_atomic(written["markdown"], study_report_markdown(report))
        if figures and request.boundary_axis:
            from xhgp.viz.search_view import render_boundary_distribution

            written["figure"] = render_boundary_distribution(
                _boundaries(outcomes, request.tolerance),
                out / "boundaries.png",
                f"{spec.name}: {request.boundary_axis}",
            )
    return StudySearchRun(spec, request, outcomes, report, written)


def _boundaries(outcomes: list[PairOutcome], tolerance: float) -> dict[str, list[float | None]]:
    """{`scenario / predictor`: each pair's boundary midpoint (None: no flip located within the bounds)}."""
    out: dict[str, list[float | None]] = {}
    for o in outcomes:
        middle = 0.5 * (o.boundary[0] + o.boundary[1]) if _located(o.boundary, tolerance) else None
        out.setdefault(f"{o.scenario} / {o.predictor}", []).append(middle)
    return out


def _located(boundary: tuple[float, float] | None, tolerance: float) -> bool:
    """Whether a flip was located to the tolerance (an interval left wider: nothing measurable inside it)."""
    return boundary is not None and boundary[1] - boundary[0] <= tolerance + 1e-9


def _quantiles(values: list[float]) -> dict | None:
    if not values:
        return None
    q = np.quantile(np.asarray(values, dtype=float), [0.0, 0.25, 0.5, 0.75, 1.0])
    return dict(zip(("min", "q25", "median", "q75", "max"), (round(float(v), 4) for v in q), strict=True))


def study_report_json(spec: StudySpec, request: SearchRequest, outcomes: list[PairOutcome]) -> dict:
    """The study search's report: the request, every pair's outcome, and per (scenario, predictor) how many
    samples fail and the distribution of the boundaries over the samples."""
    groups: dict[tuple[str, str], list[PairOutcome]] = {}
    for o in outcomes:
        groups.setdefault((o.scenario, o.predictor), []).append(o)
    summary = []
    for (scenario, predictor), group in groups.items():
        located = [o.boundary for o in group if _located(o.boundary, request.tolerance)]
        summary.append(
            {
                "scenario": scenario,
                "predictor": predictor,
                "samples": len(group),
                "with_failure": sum(o.failures > 0 for o in group),
                "with_flip": sum(o.boundary is not None for o in group),
                "with_boundary": len(located),
                "boundary": _quantiles([0.5 * (lo + hi) for lo, hi in located]),
                "evaluations": sum(o.evaluations for o in group),
            }
        )
    return {
        "format": STUDY_REPORT_FORMAT,
        "study": spec.name,
        "file": Path(spec.file).name,
        "request": asdict(request),
        "summary": summary,
        "pairs": [{**asdict(o), "boundary": list(o.boundary) if o.boundary else None} for o in outcomes],
    }


def study_report_markdown(report: dict) -> str:
    """The summary table per (scenario, predictor), then every pair."""
    r = report["request"]
    asked = (
        f"boundary along {r['boundary_axis']} to {r['tolerance']}"
        if r["boundary_axis"]
        else f"find: sampler {r['sampler']}, budget {r['budget']}, seed {r['seed']}"
    )
    lines = [
        f"# Search over samples: {report['study']}",
        "",
        f"{asked}; {len(report['pairs'])} (sample, predictor) searches.",
        "",
    ]
    if r["boundary_axis"]:
        lines += [
            "| scenario | predictor | samples | with a failure | with a flip | located | "
            "boundary min / q25 / median / q75 / max |",
            "|---|---|---|---|---|---|---|",
        ]
    else:
        lines += [
            "| scenario | predictor | samples | with a failure | evaluations |",
            "|---|---|---|---|---|",
        ]
    for s in report["summary"]:
        if not r["boundary_axis"]:
            lines.append(
                f"| {s['scenario']} | {s['predictor']} | {s['samples']} | {s['with_failure']} | {s['evaluations']} |"
            )
            continue
        b = s["boundary"]
        spread = (
            " / ".join(significant_text(b[k]) for k in ("min", "q25", "median", "q75", "max")) if b else "-"
        )
        lines.append(
            f"| {s['scenario']} | {s['predictor']} | {s['samples']} | {s['with_failure']} | "
            f"{s['with_flip']} | {s['with_boundary']} | {spread} |"
        )
    lines += [
        "",
        "| scenario | sample | predictor | evaluations | failures | smallest margin | boundary |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in report["pairs"]:
        b = "-" if p["boundary"] is None else f"[{p['boundary'][0]:.3g}, {p['boundary'][1]:.3g}]"
        lines.append(
            f"| {p['scenario']} | {p['token']} | {p['predictor']} | {p['evaluations']} | {p['failures']} | "
            f"{significant_text(p['smallest_margin'])} | {b} |"
        )
    return "\n".join(lines) + "\n"
