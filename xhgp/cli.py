"""The `xhgp` command line: thin sub-commands over functions you can also call from Python."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from xhgp.errors import UserError

EPILOG = """\
Every command that reads data takes --dataroot/--version and defaults to the shipped demo town
(v1.0-mini, unpacked on first use into ~/.cache/xhgp or $XHGP_CACHE).
"""


def _add_data_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--dataroot",
        default=None,
        help="nuScenes-format dataroot (real nuScenes or `xhgp synth` output); default: the demo town",
    )
    p.add_argument(
        "--version",
        default=None,
        help="table directory inside the dataroot, e.g. v1.0-mini, v1.0-trainval (default: the only one)",
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="xhgp",
        description="XHGP counterfactual laboratory: explainable heterograph motion prediction on nuScenes-format data.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "synth",
        help="simulate the synthetic town with SUMO and write it as a nuScenes-format dataroot",
        description=(
            "Build the town's road network, simulate cars, trucks, buses, bicycles, motorcycles and pedestrians "
            "at 0.5 s with SUMO, cut 20 s scenes that follow an ego car, and write the 13 nuScenes v1.0 tables, "
            "the map expansion 1.3 files and maps/prediction/prediction_scenes.json. The same seed gives "
            "byte-identical files. Needs the synth extra (pip install 'xhgp[synth]')."
        ),
    )
    p.add_argument("--out", required=True, type=Path, help="output dataroot (must not exist, or be empty)")
    p.add_argument(
        "--seed",
        type=_positive_int,
        default=None,
        help="random seed of the traffic (default 0; with --demo, 7: the shipped demo's seed)",
    )
    p.add_argument(
        "--version", default="v1.0-trainval", help="name of the table directory (default v1.0-trainval)"
    )
    from xhgp.synth.pipeline import DEFAULT_SCENES

    for split, n in DEFAULT_SCENES.items():
        p.add_argument(
            f"--{split.replace('_', '-')}-scenes",
            type=_positive_int,
            default=n,
            dest=f"scenes_{split}",
            metavar="N",
            help=f"scenes in the {split} split (default {n})",
        )
    p.add_argument(
        "--demo",
        action="store_true",
        help="build the demo set instead: 10 mini scenes chosen to hold the paper's situations",
    )
    p.add_argument(
        "--archive",
        type=Path,
        default=None,
        help="also pack the dataroot into this reproducible .tar.xz (how the shipped demo is made)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser(
        "demo",
        help="load a dataset (the demo town by default), draw a scene and write a summary",
        description="Load the dataset through nuscenes-devkit, draw one prediction sample and summarise the tables, "
        "splits and map layers into OUT/summary.md and OUT/summary.json.",
    )
    _add_data_args(p)
    p.add_argument(
        "--out", type=Path, default=Path("outputs/demo"), help="output directory (default outputs/demo)"
    )
    p.add_argument(
        "--token",
        default=None,
        help="prediction token INSTANCE_SAMPLE to draw (default: one in a roundabout, else the first)",
    )
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser(
        "extract",
        help="extract a split's prediction samples into the Scene cache (parallel, resumable)",
        description="Extract every prediction token of a split into typed Scenes (focal agent, agents, lane "
        "graph, ground-truth traversal) through nuscenes-devkit, and pack their heterographs for training. "
        "The cache is keyed by the dataset, split, settings and code version; an interrupted run resumes; "
        "corrupt entries are reported and extracted again.",
    )
    _add_data_args(p)
    p.add_argument("--split", required=True, help="mini_train, mini_val, train, train_val or val")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="cache directory (default: ~/.cache/xhgp/scenes or $XHGP_CACHE)",
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help="parallel processes (default: all cores)",
    )
    p.add_argument(
        "--limit", type=_positive_int, default=None, help="only the split's first N tokens (a quick look)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_extract)

    p = sub.add_parser(
        "show",
        help="draw one prediction sample as its Scene: lane nodes, agents, history, future, graph edges",
        description="Draw a Scene in the focal agent's frame (+y ahead): lane nodes with direction arrows and "
        "stop-line / crosswalk / traffic-light flags, agents as oriented boxes coloured by type, 2 s "
        "histories dashed, the recorded future, and with --edges the heterograph's edges by type.",
    )
    _add_data_args(p)
    p.add_argument(
        "--token",
        default=None,
        help="prediction token INSTANCE_SAMPLE (default: a moving vehicle of the demo)",
    )
    p.add_argument(
        "--edges", action=argparse.BooleanOptionalAction, default=False, help="draw the heterograph's edges"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("outputs/show/scene.png"),
        help="PNG to write (default outputs/show/scene.png)",
    )
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("train", help="train XHGP from a YAML config (checkpoints every epoch, resumable)",
                       description="Train the model: min-ADE over the K modes + behaviour cloning of the lane-graph "
                       "traversal, AdamW with a step learning rate, horizontal flips. Writes last.pt every epoch "
                       "(a rerun resumes from it), best.pt by validation minADE_5, log.csv, log.json and curves.png.")  # fmt: skip
    p.add_argument("--config", required=True, type=Path, help="YAML training config (see configs/)")
    p.add_argument(
        "--out", type=Path, default=Path("outputs/train"), help="run directory (default outputs/train)"
    )
    p.add_argument("--device", default="cpu", help="cpu (default) or cuda")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("eval", help="nuScenes metrics of a checkpoint (devkit compute_metrics) next to the devkit's baselines",
                       description="Predict every token of a split, score the predictions with nuscenes-devkit's own "
                       "compute_metrics (minADE_5/10, miss rate 5/10 at 2 m, minFDE_1, off-road rate via the "
                       "memory-light version) and put the devkit's ConstantVelocityHeading and PhysicsOracle "
                       "baselines in the same table, from the same run.")  # fmt: skip
    _add_data_args(p)
    p.add_argument("--checkpoint", type=Path, default=None, help="a checkpoint (default: the shipped one)")
    p.add_argument("--split", required=True, help="mini_train, mini_val, train, train_val or val")
    p.add_argument("--limit", type=_positive_int, default=None, help="only the split's first N tokens")
    p.add_argument("--seed", type=_positive_int, default=0, help="seed of the traversal and latent sampling")
    p.add_argument(
        "--submission",
        type=Path,
        default=None,
        help="also write the predictions in the nuScenes submission format",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="write the table as Markdown and JSON here (a directory)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("predict", help="draw the model's 10 modes for one sample on its Scene picture",
                       description="Predict one sample and draw the paper's figure: 2 s history dashed black, recorded "
                       "future dashed, ten modes coloured by probability (colour bar) and widths by probability.")  # fmt: skip
    _add_data_args(p)
    p.add_argument(
        "--token",
        default=None,
        help="prediction token INSTANCE_SAMPLE (default: a moving vehicle of the demo)",
    )
    p.add_argument("--checkpoint", type=Path, default=None, help="a checkpoint (default: the shipped one)")
    p.add_argument("--seed", type=_positive_int, default=0, help="seed of the traversal and latent sampling")
    p.add_argument("--out", type=Path, default=Path("outputs/predict/prediction.png"), help="PNG to write")
    p.set_defaults(func=cmd_predict)

    cf = sub.add_parser("cf", help="counterfactual scenario files: check, expand, show (see docs/dsl.md)",
                        description="Work with counterfactual scenario files (YAML, schema dsl/schema/scenario-1.schema.json).")  # fmt: skip
    cf_sub = cf.add_subparsers(dest="cf_command", required=True, metavar="ACTION")
    p = cf_sub.add_parser("check", help="validate and compile scenario files without running a model",
                          description="Load, validate, expand sweeps, bind to the base scene, apply every edit and run "
                          "the plausibility checks. Every problem of every file is reported with file:line:column; "
                          "exit status 2 if any file has an error. Nothing is written.")  # fmt: skip
    p.add_argument("files", nargs="+", type=Path, help="scenario files")
    _add_data_args(p)
    p.set_defaults(func=cmd_cf_check)
    p = cf_sub.add_parser("expand", help="print a file's resolved variants (extends and sweeps applied) as YAML",
                          description="Resolve extends and sweeps and print every variant with its stable id, label and "
                          "parameters, as YAML. Validates before and after expansion; does not open the dataset.")  # fmt: skip
    p.add_argument("file", type=Path, help="a scenario file")
    p.set_defaults(func=cmd_cf_expand)
    p = cf_sub.add_parser("show", help="draw each variant's counterfactual Scene next to the factual one",
                          description="Compile a scenario file and write one PNG per variant: the factual Scene "
                          "and the edited one side by side, with the edits' provenance in the title.")  # fmt: skip
    p.add_argument("file", type=Path, help="a scenario file")
    p.add_argument(
        "--out", type=Path, default=Path("outputs/cf"), help="directory for the PNGs (default outputs/cf)"
    )
    _add_data_args(p)
    p.set_defaults(func=cmd_cf_show)
    return parser


def cmd_cf_show(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from dsl.compiler import SceneProvider, compile_file
    from xhgp.viz.scene_view import comparison_figure

    compiled = compile_file(args.file, SceneProvider(args.dataroot, args.version))
    args.out.mkdir(parents=True, exist_ok=True)
    for c in compiled:
        name = c.variant.source.data.get("name", args.file.stem)
        title = f"{name} [{c.variant.label}]\n" + "\n".join(c.provenance)
        fig, _ = comparison_figure(c.base, c.scene, title)
        path = args.out / f"{name}-{c.variant.id}.png"
        fig.savefig(path)
        plt.close(fig)
        print(f"wrote {path}")
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from xhgp.train import train
    from xhgp.train_config import load_train_config

    best = train(load_train_config(args.config), args.out, args.device, progress=not args.quiet)
    print(json.dumps({"run": str(args.out), "best": best}, indent=2))
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from xhgp.checkpoint import load_checkpoint, resolve_checkpoint
    from xhgp.data.dataset import open_nuscenes
    from xhgp.evaluate import evaluate, table_markdown

    model, _ = load_checkpoint(resolve_checkpoint(args.checkpoint))
    nusc = open_nuscenes(args.dataroot, args.version)
    table = evaluate(
        model, nusc, args.split, args.limit, args.seed, submission=args.submission, progress=not args.quiet
    )
    text = table_markdown(table)
    print(text, end="")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "eval.md").write_text(text)
        (args.out / "eval.json").write_text(json.dumps(table, indent=2))
    return 0


def cmd_predict(args: argparse.Namespace) -> int:
    import numpy as np
    import torch
    from torch_geometric.loader import DataLoader

    from xhgp.checkpoint import load_checkpoint, resolve_checkpoint
    from xhgp.data.dataset import open_nuscenes
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.graph import build_heterograph
    from xhgp.viz.prediction_view import render_prediction
    from xhgp.viz.scene_picker import pick_token

    model, _ = load_checkpoint(resolve_checkpoint(args.checkpoint))
    nusc = open_nuscenes(args.dataroot, args.version)
    token = args.token or pick_token(nusc)
    _split_token(nusc, token)
    scene = SceneExtractor(nusc).scene(token)
    batch = next(iter(DataLoader([build_heterograph(scene)], batch_size=1)))
    with torch.no_grad():
        out = model(batch, torch.Generator().manual_seed(args.seed))
    modes, probs = out.modes[0].numpy(), out.probabilities[0].numpy()
    picture = render_prediction(
        scene, modes, probs, args.out, title=f"{token[:8]}…  XHGP, {len(probs)} modes"
    )
    best = int(np.argmax(probs))
    print(
        f"wrote {picture}; most probable mode p={probs[best]:.2f}, ends at ({modes[best, -1, 0]:.1f}, {modes[best, -1, 1]:.1f}) m"
    )
    return 0


def cmd_cf_check(args: argparse.Namespace) -> int:
    from dsl.compiler import SceneProvider, compile_file
    from dsl.errors import ScenarioError

    provider = SceneProvider(args.dataroot, args.version)
    failed = 0
    for path in args.files:
        try:
            compiled = compile_file(path, provider)
        except ScenarioError as exc:
            failed += 1
            print(str(exc), file=sys.stderr)
            continue
        warnings = {str(w) for c in compiled for w in c.warnings}
        for w in sorted(warnings):
            print(w)
        print(f"{path}: ok, {len(compiled)} variant(s), {len(warnings)} warning(s)")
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


def cmd_extract(args: argparse.Namespace) -> int:
    from xhgp.data.cache import extract_split
    from xhgp.data.dataset import open_nuscenes

    nusc = open_nuscenes(args.dataroot, args.version)
    result = extract_split(
        nusc, args.split, args.out, workers=max(1, args.workers), progress=not args.quiet, limit=args.limit
    )
    rate = result.extracted / result.seconds if result.seconds > 0 else 0.0
    print(json.dumps({
        "cache": str(result.directory), "tokens": result.tokens, "extracted": result.extracted,
        "reused": result.reused, "corrupt_reextracted": result.corrupt, "failed": len(result.failed),
        "seconds": round(result.seconds, 2), "samples_per_s": round(rate, 1),
    }, indent=2))  # fmt: skip
    for token, why in sorted(result.failed.items())[:20]:
        print(f"failed {token}: {why}", file=sys.stderr)
    if result.failed:
        raise UserError(
            f"{len(result.failed)} of {result.tokens} samples could not be extracted (listed above)"
        )
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from xhgp.data.dataset import open_nuscenes
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.graph import build_heterograph
    from xhgp.viz.scene_picker import pick_token
    from xhgp.viz.scene_view import render_scene

    nusc = open_nuscenes(args.dataroot, args.version)
    token = args.token or pick_token(nusc)
    _split_token(nusc, token)
    scene = SceneExtractor(nusc).scene(token)
    graph = build_heterograph(scene) if args.edges else None
    path = render_scene(scene, args.out, graph)
    print(f"wrote {path}: {len(scene.lanes)} lane nodes, {len(scene.vehicles())} vehicles, "
          f"{len(scene.pedestrians())} pedestrians, traversal {list(scene.traversal.node_sequence)}")  # fmt: skip
    return 0


def cmd_synth(args: argparse.Namespace) -> int:
    from xhgp.synth.pipeline import SynthSettings, synthesize

    if args.demo:
        from xhgp.synth.demo_builder import build_demo

        situations = build_demo(args.out, seed=7 if args.seed is None else args.seed, progress=not args.quiet)
        result = {"dataroot": str(args.out), "situations": situations}
    else:
        scenes = {k[len("scenes_") :]: v for k, v in vars(args).items() if k.startswith("scenes_")}
        result = synthesize(
            args.out,
            SynthSettings(seed=args.seed or 0, scenes=scenes, version=args.version),
            progress=not args.quiet,
        )
    if args.archive:
        from xhgp.synth.demo_builder import pack

        pack(args.out, args.archive)
        result["archive"] = str(args.archive)
    print(json.dumps(result, indent=2))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from xhgp.data.dataset import open_nuscenes
    from xhgp.data.summary import summarize_dataset, summary_markdown
    from xhgp.viz.sample_view import render_sample
    from xhgp.viz.scene_picker import pick_token

    nusc = open_nuscenes(args.dataroot, args.version)
    summary = summarize_dataset(nusc)
    token = args.token or pick_token(nusc)
    instance, sample = _split_token(nusc, token)
    args.out.mkdir(parents=True, exist_ok=True)
    from nuscenes.map_expansion.map_api import NuScenesMap

    location = nusc.get("log", nusc.get("scene", nusc.get("sample", sample)["scene_token"])["log_token"])[
        "location"
    ]
    picture = render_sample(
        nusc,
        NuScenesMap(nusc.dataroot, location),
        sample,
        args.out / "scene.png",
        focal_instance=instance,
        title=f"{token[:8]}…_{sample[:8]}… ({location})",
    )
    summary["picture"] = {"token": token, "path": str(picture)}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    (args.out / "summary.md").write_text(summary_markdown(summary))
    print(summary_markdown(summary))
    print(f"wrote {picture}, {args.out / 'summary.md'} and {args.out / 'summary.json'}")
    return 0


def _split_token(nusc, token: str) -> tuple[str, str]:
    parts = token.split("_")
    if len(parts) != 2:
        raise UserError(f"--token {token!r}: expected INSTANCE_SAMPLE (two tokens joined by one underscore)")
    instance, sample = parts
    try:
        nusc.get("instance", instance)
        nusc.get("sample", sample)
    except KeyError:
        raise UserError(
            f"--token {token!r}: no such instance or sample in {nusc.dataroot} ({nusc.version})"
        ) from None
    return instance, sample


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as exc:
        from dsl.errors import ScenarioError

        if isinstance(exc, ScenarioError):
            print(str(exc), file=sys.stderr)  # already located, one line per problem
        else:
            print(f"xhgp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"xhgp {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
