"""Model commands: `train`, `eval`, `predict`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from xhgp.cli.common import (
    add_checkpoint_arg,
    add_data_args,
    add_out_arg,
    add_quiet_arg,
    add_seed_arg,
    add_token_arg,
    positive_int,
)
from xhgp.finite_json import strict_dumps, with_reasons


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train XHGP from a YAML config (checkpoints every epoch, resumable)",
        description="Train the model: min-ADE over the K modes + behaviour cloning of the lane-graph "
        "traversal, AdamW with a step learning rate, horizontal flips. Writes last.pt every epoch (a rerun "
        "resumes from it), best.pt by validation minADE_5, log.csv, log.json, curves.png and machine.json "
        "(the CPU and kernel path of each start: two CPUs need not train alike).",
    )
    p.add_argument("--config", required=True, type=Path, help="YAML training config (see configs/)")
    add_out_arg(p, Path("outputs/train"), "run directory")
    p.add_argument("--device", default="cpu", help="cpu (default) or cuda")
    add_quiet_arg(p)
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "eval",
        help="nuScenes metrics of a checkpoint (devkit compute_metrics) next to the devkit's baselines",
        description="Predict every token of a split, score the predictions with nuscenes-devkit's own "
        "compute_metrics (minADE_5/10, miss rate 5/10 at 2 m, minFDE_1, off-road rate via the memory-light "
        "version) and put the devkit's ConstantVelocityHeading and PhysicsOracle baselines in the same "
        "table, from the same run. Two more tables: the false stops (probability on modes slower than 1 m/s "
        "at 6 s for cars still driving faster than 5 m/s) and, on every sample, that probability against "
        "the recorded share of cars that stop, with its Brier score (a model that slows everywhere predicts "
        "more than is recorded).",
    )
    add_data_args(p)
    add_checkpoint_arg(p)
    p.add_argument("--split", required=True, help="mini_train, mini_val, train, train_val or val")
    p.add_argument("--limit", type=positive_int, default=None, help="only the split's first N tokens")
    add_seed_arg(p)
    p.add_argument(
        "--submission",
        type=Path,
        default=None,
        help="also write the predictions in the nuScenes submission format",
    )
    add_out_arg(p, None, "write the table as Markdown and JSON here (a directory)")
    add_quiet_arg(p)
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser(
        "predict",
        help="draw the model's 10 modes for one sample on its Scene picture",
        description="Predict one sample and draw the paper's figure: 2 s history dashed black, recorded "
        "future dashed, ten modes coloured by probability (colour bar) and widths by probability.",
    )
    add_data_args(p)
    add_token_arg(p)
    add_checkpoint_arg(p)
    add_seed_arg(p)
    add_out_arg(p, Path("outputs/predict/prediction.png"), "PNG to write")
    p.set_defaults(func=cmd_predict)


def cmd_train(args: argparse.Namespace) -> int:
    from xhgp.training.config import load_train_config
    from xhgp.training.train import train

    best = train(load_train_config(args.config), args.out, args.device, progress=not args.quiet)
    print(json.dumps({"run": str(args.out), "best": best}, indent=2))
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from xhgp.data.dataset import open_nuscenes
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
    from xhgp.training.evaluate import evaluate, table_markdown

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
        (args.out / "eval.json").write_text(strict_dumps(with_reasons(table), indent=2))
    return 0


def cmd_predict(args: argparse.Namespace) -> int:
    import numpy as np

    from xhgp.data.dataset import open_nuscenes
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.inference import predict_samples
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
    from xhgp.viz.prediction_view import render_prediction
    from xhgp.viz.scene_picker import pick_token

    model, _ = load_checkpoint(resolve_checkpoint(args.checkpoint))
    nusc = open_nuscenes(args.dataroot, args.version)
    token = args.token or pick_token(nusc)
    scene = SceneExtractor(nusc).scene(token)
    prediction = predict_samples(model, [scene], seed=args.seed)[0]
    modes, probs = prediction.modes, prediction.probabilities
    picture = render_prediction(
        scene, modes, probs, args.out, title=f"{token[:8]}…  XHGP, {len(probs)} modes"
    )
    best = int(np.argmax(probs))
    print(
        f"wrote {picture}; most probable mode p={probs[best]:.2f}, "
        f"ends at ({modes[best, -1, 0]:.1f}, {modes[best, -1, 1]:.1f}) m"
    )
    return 0
