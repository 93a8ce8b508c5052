"""Counterfactual scenario commands: `cf check`, `cf expand`, `cf show`, `cf run`."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

from runner.defaults import DEFAULT_NOISE_SEEDS, MAX_NOISE_SEEDS
from xhgp.cli.common import (
    add_checkpoint_arg,
    add_data_args,
    add_out_arg,
    add_predictor_args,
    bounded_int,
    non_negative_int,
    positive_float,
    positive_int,
    predictor_specs,
)
from xhgp.errors import UserError
from xhgp.names import EXPLANATION_METHODS

if TYPE_CHECKING:
    from runner.search.run_search import SearchRequest

RUN_EPILOG = """\
exit status: 0 when every expectation holds (declared known failures included), 1 when an expectation,
a variant or a golden comparison fails, 2 for a bad file or bad arguments (nothing is written then).

examples:
  xhgp cf run scenarios/paper/*.yaml                      # reports and figures in outputs/cf-run
  xhgp cf run my.yaml --format json > report.json         # the JSON report (runner/schema/...)
  xhgp cf run my.yaml --golden tests/golden --update      # pin the current report as a golden file
  xhgp cf run my.yaml --golden tests/golden               # compare with it (tolerances: docs/runner.md)
  xhgp cf run my.yaml --watch                             # run again on every save (the model stays warm)
  xhgp cf run scenarios/paper/*.yaml --predictor xhgp-town --predictor physics:oracle
                                                          # one report per predictor and the matrix
"""


def register(sub: argparse._SubParsersAction) -> None:
    cf = sub.add_parser(
        "cf",
        help="counterfactual scenario files: check, expand, show, run (see docs/dsl.md)",
        description="Work with counterfactual scenario files (YAML, schema dsl/schema/scenario-1.schema.json).",
    )
    cf_sub = cf.add_subparsers(dest="cf_command", required=True, metavar="ACTION")
    for add in (
        _add_check,
        _add_expand,
        _add_show,
        _add_run,
        _add_study,
        _add_faithfulness,
        _add_training_data,
        _add_search,
    ):
        add(cf_sub)


def _add_check(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf check`."""
    p = cf_sub.add_parser(
        "check",
        help="validate and compile scenario files without running a model",
        description="Load, validate, expand sweeps, bind to the base scene, apply every edit, parse the "
        "expectations and run the plausibility checks. Every problem of every file is reported with "
        "file:line:column; exit status 2 if any file has an error. Nothing is written.",
    )
    p.add_argument("files", nargs="+", type=Path, help="scenario files")
    add_data_args(p)
    p.set_defaults(func=cmd_cf_check)


def _add_expand(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf expand`."""
    p = cf_sub.add_parser(
        "expand",
        help="print a file's resolved variants (extends and sweeps applied) as YAML",
        description="Resolve extends and sweeps and print every variant with its stable id, label and "
        "parameters, as YAML. Validates before and after expansion; does not open the dataset.",
    )
    p.add_argument("file", type=Path, help="a scenario file")
    p.set_defaults(func=cmd_cf_expand)


def _add_show(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf show`."""
    p = cf_sub.add_parser(
        "show",
        help="draw each variant's counterfactual Scene next to the factual one",
        description="Compile a scenario file and write one PNG per variant: the factual Scene and the "
        "edited one side by side (lane node ids labelled, inserted / moved agents outlined, dropped "
        "lane nodes as faded red circles), with the edits' provenance in the title.",
    )
    p.add_argument("file", type=Path, help="a scenario file")
    add_out_arg(p, Path("outputs/cf"), "directory for the PNGs")
    add_data_args(p)
    p.set_defaults(func=cmd_cf_show)


def _add_run(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf run`."""
    p = cf_sub.add_parser(
        "run",
        help="run scenario files through the model: factual vs counterfactual diffs, expectations, reports",
        description=textwrap.fill(
            "Predict the factual sample and every variant with the same per-sample random stream, diff them "
            "(matched modes, probability mass moved, speeds, manoeuvres, accuracy against the recorded future, route and "
            "lane-visit probabilities, clearance to inserted or moved agents, attention), report the noise floor that "
            "sampling alone gives, check the file's expectations, and write OUT/<scenario>/report.json, report.md and "
            "one PNG per variant.",
            100,
        ),
        epilog=RUN_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("files", nargs="+", type=Path, help="scenario files")
    add_predictor_args(p)
    add_out_arg(p, Path("outputs/cf-run"), "output directory (one sub-directory per scenario)")
    p.add_argument(
        "--format", choices=("text", "json", "md"), default="text", help="what is printed (default text)"
    )
    p.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        help="run seed of the model's sampling (default: each file's model_seed, else 0)",
    )
    _add_noise_seeds(p, "for the noise floor")
    p.add_argument(
        "--samples",
        type=positive_int,
        default=None,
        help="trajectories sampled per prediction (default: the model's, 1000)",
    )
    p.add_argument(
        "--figures", action=argparse.BooleanOptionalAction, default=True, help="write the PNGs (default yes)"
    )
    p.add_argument("--golden", type=Path, default=None, help="compare each report with DIR/<scenario>.json")
    p.add_argument(
        "--update", action="store_true", help="with --golden: write the goldens instead of comparing"
    )
    _add_run_modes(p)
    add_data_args(p)
    p.set_defaults(func=cmd_cf_run)


def _add_noise_seeds(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--noise-seeds",
        type=bounded_int(0, MAX_NOISE_SEEDS),
        default=DEFAULT_NOISE_SEEDS,
        help=f"other seeds the factual sample is predicted at, {what} (default {DEFAULT_NOISE_SEEDS}, at "
        f"most {MAX_NOISE_SEEDS})",
    )


def _add_run_modes(p: argparse.ArgumentParser) -> None:
    """`cf run`'s ways of running: keep going, explain, watch, re-simulate."""
    p.add_argument(
        "--keep-going",
        action="store_true",
        help="a variant that cannot be compiled or predicted becomes a failed result instead of an error",
    )
    p.add_argument(
        "--explain",
        nargs="?",
        const="attention",
        default=None,
        choices=EXPLANATION_METHODS,
        metavar="METHOD",
        help="also explain the factual and every counterfactual prediction and report which "
        f"interactions gained or lost importance (METHOD: {', '.join(EXPLANATION_METHODS)}; default attention)",
    )
    p.add_argument(
        "--explain-target",
        default="best",
        help="with --explain: best (default), mode:K, minade, route[:LANE]",
    )
    p.add_argument(
        "--watch",
        action="store_true",
        help="after the first run, keep the model, the data and the re-simulation warm and run a file "
        "again each time it (or a file it extends) is saved; a file saved with an error shows the error "
        "and the watch goes on (Ctrl-C stops)",
    )
    p.add_argument(
        "--resim",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="on a town dataroot, re-simulate variants with world edits to give them a true counterfactual "
        "future (default yes; docs/resimulation.md)",
    )


def _add_study(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf study`."""
    p = cf_sub.add_parser(
        "study",
        help="apply scenarios to every sample of a split: tables, intervals, the paper's figure (a study file)",
        description=textwrap.fill(
            "Run every (sample, variant) pair of a study file (docs/studies.md) plus each sample's "
            "factual prediction, store the results in OUT/results.sqlite (crash-safe: a killed study resumes, a finished "
            "one does no work, another checkpoint or setting never reuses old rows), and write per-variant tables with "
            "bootstrap intervals (variants.md / .csv), per-sample changes (changes.csv), the figure of the relative "
            "change per sweep value, and report.md with the most affected samples' cf run reports.",
            100,
        ),
        epilog="example:\n  xhgp cf study scenarios/studies/recall.yaml --workers 2\n"
        "  xhgp cf study scenarios/studies/recall-demo.yaml --executor ray --export",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", type=Path, help="a study file")
    p.add_argument(
        "--predictor",
        action="append",
        default=[],
        metavar="SPEC",
        help="what predicts (repeatable; default: the study file's checkpoint): a checkpoint, a shipped "
        "checkpoint's name, physics:cv, physics:oracle or module:callable (docs/predictors.md); with "
        "several, each gets its rows (its own study key) and predictors.md the paired differences of "
        "every other against the first",
    )
    add_out_arg(p, None, "output directory (default outputs/studies/<study name>)")
    add_executor_args(p)
    p.add_argument("--export", action="store_true", help="also write export/results.csv and results.parquet")
    p.add_argument(
        "--commit-every",
        type=positive_int,
        default=16,
        help="samples whose results go to the store in one transaction (default 16)",
    )
    p.add_argument(
        "--figures", action=argparse.BooleanOptionalAction, default=True, help="write the PNGs (default yes)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_cf_study)


def _add_faithfulness(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf faithfulness`."""
    p = cf_sub.add_parser(
        "faithfulness",
        help="re-simulate the town with each edit and score predicted against simulated changes",
        description=textwrap.fill(
            "Apply each scenario of a study file to every selected sample where it compiles (a "
            "selector that finds nothing means the edit is not meaningful there), re-simulate the town with the world "
            "edits (docs/resimulation.md), and score the predictors (default: the shipped checkpoint and the devkit's physics baselines): "
            "correlation and sign agreement of the predicted change of mean speed with the simulated change at 3 s and "
            "6 s, and minADE of the factual and counterfactual predictions against the simulated future. Writes "
            "OUT/faithfulness.md and .json.",
            100,
        ),
        epilog="example:\n  xhgp cf faithfulness scenarios/studies/faithfulness-demo.yaml\n"
        "  xhgp cf faithfulness scenarios/studies/faithfulness.yaml   (the town's val split, MODEL.md)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", type=Path, help="a study file (scenarios/studies/faithfulness*.yaml)")
    add_checkpoint_arg(p)
    p.add_argument(
        "--predictor",
        action="append",
        default=[],
        metavar="SPEC",
        help="score these predictors instead (repeatable: a checkpoint, a shipped checkpoint's name, "
        "physics:cv, physics:oracle, module:callable; docs/predictors.md); default: the checkpoint, "
        "physics:cv and physics:oracle",
    )
    add_out_arg(p, None, "output directory (default outputs/studies/<study name>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_cf_faithfulness)


def _add_training_data(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf training-data`."""
    p = cf_sub.add_parser(
        "training-data",
        help="counterfactual training samples: world edits on train samples, labelled by re-simulation",
        description=textwrap.fill(
            "Apply each scenario of a study file (world edits: a stopped or slower vehicle ahead, "
            "the leader removed, a pedestrian on the crosswalk, agents removed) to the selected samples of a town's "
            "training split, compiled by the DSL, and label each edited sample with the re-simulated future of its focal "
            "agent and the traversal along it. Never built from val, train_val or mini_val. Cached in a folder keyed "
            "by its inputs and resumable; refusals are counted with their reasons. Train on it with "
            "`counterfactual_data: [FOLDER]` in a training config. Instead of a study file, give the failure "
            "files that `xhgp cf search` wrote on a town's train samples (or its output folder): each one's "
            "edits are applied to its own sample, so hard counterfactuals found by the search are trained on.",
            100,
        ),
        epilog="examples:\n  xhgp cf training-data scenarios/training/counterfactuals.yaml --workers 2 "
        "--out data/town-train-counterfactuals\n"
        "  xhgp cf training-data outputs/search/stopped-car-train --out data/town-train-found",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "files",
        type=Path,
        nargs="+",
        metavar="FILE",
        help="a study file of world edits on a training split, or failure files / output folders of cf search",
    )
    add_out_arg(p, None, "output folder (default ~/.cache/xhgp/counterfactuals/<study name>-<key>)")
    p.add_argument(
        "--variants-per-sample",
        type=int,
        default=0,
        metavar="N",
        help="keep N variants per sample, drawn per sample from the study seed (default 0: all)",
    )
    add_executor_args(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_cf_training_data)


def add_executor_args(p: argparse.ArgumentParser) -> None:
    """--workers, --executor and --address: where a study's (or training data's) work runs."""
    p.add_argument(
        "--workers", type=positive_int, default=1, help="worker processes or Ray actors (default 1)"
    )
    p.add_argument(
        "--executor", choices=("local", "ray"), default="local", help="where the workers run (default local)"
    )
    p.add_argument(
        "--address", default=None, help="with --executor ray: the cluster's address (default: a local Ray)"
    )


SEARCH_EPILOG = """\
exit status: 0 when no evaluation fails, 1 when some do (their files are under OUT/failures/), 2 for a bad
file or bad arguments (nothing is written then).

examples:
  xhgp cf search scenarios/search/stopped-car-distance.yaml --budget 24          # find failures (TPE)
  xhgp cf search FILE --sampler random --budget 24 --seed 3                     # the baseline sampler
  xhgp cf search scenarios/search/stopped-car-distance.yaml --boundary distance --tolerance 1
                                                          # where the outcome flips, to within 1 m
  xhgp cf run OUT/failures/*.yaml                         # each failure again, the same numbers
  xhgp cf search scenarios/search/stopped-car-over-samples.yaml --boundary distance --predictor xhgp-town
      --predictor true-future --workers 2       # over samples (one line), against the re-simulated traffic
  xhgp cf training-data OUT                               # failures found on a town's train split as data
"""


def _add_search(cf_sub: argparse._SubParsersAction) -> None:
    """`xhgp cf search`."""
    from runner.search import SAMPLERS

    p = cf_sub.add_parser(
        "search",
        help="search a scenario file's sweep parameters for variants that violate its expectations",
        description=textwrap.fill(
            "A falsification search: the file's sweep axes (a range, a uniform or normal draw, a list) are the "
            "space; each evaluation is a variant with its parameters fixed, run as `cf run` runs it; the "
            "objective is the smallest margin of the file's plain expectations in noise floors (negative: "
            "it fails). Writes OUT/report.json, report.md, search.png, and each failure as a scenario file "
            "under OUT/failures/. Resumable: the trials are kept in OUT/search.sqlite (docs/search.md). Given "
            "a study file, each of its scenarios with a sweep is searched on every sample it selects, on the "
            "study executors, with the distribution of the boundaries over the samples in OUT/report.md; "
            "`--predictor true-future` adds the re-simulated traffic's own outcome as a reference.",
            100,
        ),
        epilog=SEARCH_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "file",
        type=Path,
        help="a scenario file with a sweep, or a study file: each scenario with a sweep searched on every sample",
    )
    add_predictor_args(p)
    add_out_arg(p, None, "output directory (default outputs/cf-search/<scenario or study>)")
    p.add_argument("--budget", type=positive_int, default=24, help="evaluations per predictor (default 24)")
    p.add_argument("--sampler", choices=SAMPLERS, default="tpe", help="optuna's sampler (default tpe)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="the sampler's seed (default 0)")
    p.add_argument("--objective", metavar="NAME", help="one expectation's name (default: all plain ones)")
    p.add_argument("--boundary", metavar="PARAM", help="locate where the outcome flips along PARAM instead")
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=1.0,
        help="--boundary: the interval's width, PARAM's units (default 1)",
    )
    p.add_argument("--batch", type=positive_int, default=8, help="evaluations run together (default 8)")
    _add_noise_seeds(p, "for the noise floor, the margins' unit")
    p.add_argument(
        "--resim", action=argparse.BooleanOptionalAction, default=True, help="re-simulate (default yes)"
    )
    p.add_argument(
        "--figures",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="write search.png (default yes)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_data_args(p)
    add_executor_args(p)
    p.set_defaults(func=cmd_cf_search)


def _search_request(args: argparse.Namespace) -> SearchRequest:
    """What `cf search`'s flags ask for."""
    from runner.search.run_search import SearchRequest

    return SearchRequest(
        args.budget, args.sampler, args.seed, args.objective, args.boundary, args.tolerance, args.batch
    )


def _search_study(args: argparse.Namespace) -> int:
    """`xhgp cf search STUDY_FILE`: each searched scenario on every sample of the study."""
    from dsl.study_file import load_study
    from runner.output_folder import check_writable
    from runner.search.study_search import search_study

    if args.dataroot or args.version:
        raise UserError(
            f"{args.file} is a study file: its dataroot and version are under `samples:`, not flags"
        )
    out = args.out or Path("outputs/cf-search") / load_study(args.file).name
    check_writable(out, "the search report")
    request = _search_request(args)
    done = search_study(
        args.file,
        out,
        predictor_specs(args),
        request,
        noise_seeds=args.noise_seeds,
        resimulate=args.resim,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        progress=not args.quiet,
        figures=args.figures,
    )
    for s in done.report["summary"]:
        line = f"{s['scenario']} / {s['predictor']}: {s['with_failure']} of {s['samples']} samples fail"
        if args.boundary:
            b = s["boundary"]
            line += f"; a flip on {s['with_flip']}, located on {s['with_boundary']}" + (
                f", median {b['median']:.4g} (q25 {b['q25']:.4g}, q75 {b['q75']:.4g})" if b else ""
            )
        print(line)
    print(f"wrote {done.written['report']} and {done.written['markdown']}")
    return 1 if any(o.failures for o in done.outcomes) else 0


def cmd_cf_search(args: argparse.Namespace) -> int:
    from dsl.compiler import SceneProvider
    from dsl.study_file import is_study_file
    from runner.output_folder import check_writable
    from runner.search.run_search import search_file
    from runner.search.search import SearchFile

    if is_study_file(args.file):
        return _search_study(args)
    file = SearchFile(args.file, args.objective)  # a bad file is refused before anything is loaded
    if args.boundary:
        file.axis_to_bisect(args.boundary, args.tolerance)
    out = args.out or Path("outputs/cf-search") / (file.source.data.get("name") or args.file.stem)
    check_writable(out, "the search report")
    request = _search_request(args)
    done = search_file(
        args.file,
        out,
        predictor_specs(args),
        request,
        noise_seeds=args.noise_seeds,
        provider=SceneProvider(args.dataroot, args.version),
        resimulate=args.resim,
        figures=args.figures,
        progress=not args.quiet,
    )
    failing = 0
    for o in done.outcomes:
        failing += len(o.failures)
        line = f"{o.predictor}: {len(o.failures)} of {len(o.evaluations)} evaluations fail"
        if o.failures:
            worst = o.failures[0]
            line += f"; smallest margin {worst.margin:.3g} ({worst.deciding}) at " + ", ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in worst.params.items()
            )
        if o.boundary_axis is not None:
            line += (
                f"; boundary of {o.boundary_axis} in [{o.boundary[0]:.4g}, {o.boundary[1]:.4g}]"
                if o.boundary
                else f"; the outcome does not flip along {o.boundary_axis}"
            )
        print(line)
    print(f"wrote {done.written['report']} and {done.written['markdown']}")
    return 1 if failing else 0


def cmd_cf_training_data(args: argparse.Namespace) -> int:
    from runner.studies.training_data import build_training_data, summary_markdown

    if args.variants_per_sample < 0:
        raise UserError(f"--variants-per-sample must be 0 (all) or more, found {args.variants_per_sample}")
    result = build_training_data(
        args.files,
        args.out,
        args.workers,
        args.executor,
        args.address,
        args.variants_per_sample,
        progress=not args.quiet,
    )
    print(summary_markdown(result), end="")
    print(f"train on it with `counterfactual_data: [{result.directory}]` in a training config")
    return 0


def cmd_cf_faithfulness(args: argparse.Namespace) -> int:
    from dsl.study_file import load_study
    from runner.output_folder import check_writable
    from runner.studies.faithfulness import faithfulness_markdown, run_faithfulness, write_faithfulness

    out = args.out or Path("outputs/studies") / load_study(args.file).name
    check_writable(out, "the faithfulness tables")
    specs = predictor_specs(args) if args.predictor else None
    rows = run_faithfulness(args.file, args.checkpoint, progress=not args.quiet, predictors=specs)
    written = write_faithfulness(rows, out)
    print(faithfulness_markdown(rows), end="")
    print(f"wrote {written} and faithfulness.json")
    return 0


def cmd_cf_study(args: argparse.Namespace) -> int:
    from runner.studies.pipeline import study_and_reports
    from runner.studies.report_text import compact_summary, predictors_summary

    done = study_and_reports(
        args.file,
        args.out,
        args.workers,
        args.executor,
        args.address,
        progress=not args.quiet,
        commit_every=args.commit_every,
        predictors=args.predictor,
        export=args.export,
        figures=args.figures,
    )
    results, differences, out, written = done.results, done.differences, done.out, done.written
    for line in results[0].integrity.lines():
        print(f"store: {line}", file=sys.stderr)
    for result in results:
        if len(results) > 1:
            print(f"== {result.predictor.name}")
        print(compact_summary(result), end="")
        print(
            f"{len(result.tokens)} samples ({result.evaluated} evaluated, {result.reused} reused), "
            f"{len(result.failed_rows)} failed pairs, {result.seconds:.1f} s"
        )
    if len(results) > 1:
        print(predictors_summary(results, differences), end="")
        print(f"wrote {written['predictors']} and the reports of each predictor under {out}")
    else:
        print(f"wrote {written['report']}")
    return 0


def cmd_cf_check(args: argparse.Namespace) -> int:
    from dsl.compiler import SceneProvider, compile_file
    from dsl.study_file import is_study_file, load_study
    from xhgp.problems import ScenarioError

    provider = SceneProvider(args.dataroot, args.version)
    failed = 0
    for path in args.files:
        try:
            if is_study_file(path):
                from runner.studies.preflight import check_study

                spec = load_study(path)
                check_study(spec, SceneProvider())
                print(
                    f"{path}: ok, a study file: {len(spec.scenarios)} scenario(s), {len(spec.variants)} "
                    f"variant(s) applied to split {spec.samples.split}"
                )
                continue
            compiled = compile_file(path, provider)
        except ScenarioError as exc:
            failed += 1
            print(str(exc), file=sys.stderr)
            continue
        warnings = {str(w) for c in compiled for w in c.warnings}
        for w in sorted(warnings):
            print(w)
        expectations = sum(len(c.expectations) for c in compiled[:1])
        print(
            f"{path}: ok, {len(compiled)} variant(s), {expectations} expectation(s), {len(warnings)} warning(s)"
        )
    if failed:
        raise UserError(f"{failed} of {len(args.files)} file(s) have errors (listed above)")
    return 0


def cmd_cf_expand(args: argparse.Namespace) -> int:
    import yaml

    from dsl.compose import load_document
    from dsl.sweeps import expand

    variants = expand(load_document(args.file))
    out = [{"id": v.id, "label": v.label, "params": v.params, "scenario": v.source.data} for v in variants]
    print(yaml.safe_dump(out, sort_keys=False, default_flow_style=None, width=110), end="")
    return 0


def cmd_cf_show(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from dsl.compiler import SceneProvider, compile_file
    from xhgp.viz.scene_view import comparison_figure

    compiled = compile_file(args.file, SceneProvider(args.dataroot, args.version))
    args.out.mkdir(parents=True, exist_ok=True)
    for c in compiled:
        name = c.variant.source.data.get("name", args.file.stem)
        title = f"{name} [{c.variant.label}]\n" + "\n".join(c.provenance)
        fig, _ = comparison_figure(c.base, c.scene, title, c.edited_agents)
        path = args.out / f"{name}-{c.variant.id}.png"
        fig.savefig(path)
        plt.close(fig)
        print(f"wrote {path}")
    return 0


def cmd_cf_run(args: argparse.Namespace) -> int:
    from dsl.compiler import SceneProvider
    from runner.output_folder import check_writable
    from runner.resim_warmup import warm_resimulators

    if args.update and args.golden is None:
        raise UserError("--update needs --golden DIR (the directory of the golden reports)")
    if args.watch and args.golden is not None:
        raise UserError(
            "--watch re-runs files as they are saved; compare with goldens in a run without --watch"
        )
    check_writable(args.out, "the reports")  # before the model is loaded
    specs = predictor_specs(args)
    provider = SceneProvider(args.dataroot, args.version)
    # SUMO replays towards each file's sample in its worker while torch and the predictors load
    warm = warm_resimulators(args.files, provider) if args.resim else {}
    try:
        from runner.single.run import Runner
        from runner.single.run_files import run_files

        runner = Runner.from_specs(
            specs,
            args.samples,
            provider=provider,
            resimulators=warm,
            noise_seeds=args.noise_seeds,
            seed=args.seed,
            keep_going=args.keep_going,
            explain=args.explain,
            explain_target=args.explain_target,
            resimulate=args.resim,
        )
    except BaseException:
        for resim in warm.values():
            resim.close()
        raise
    try:
        if args.watch:
            from runner.single.watch import file_changes, watch

            return watch(args.files, args.out, runner, file_changes(args.files), args.format, args.figures)
        return run_files(
            args.files,
            args.out,
            runner=runner,
            fmt=args.format,
            figures=args.figures,
            golden=args.golden,
            update=args.update,
        )
    finally:
        runner.close()  # the re-simulation worker stops before the interpreter does
