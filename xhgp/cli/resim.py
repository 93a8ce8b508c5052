"""Re-simulation commands: `resim check` (an unedited replay reproduces the recorded futures)."""

from __future__ import annotations

import argparse
import json
import time

from xhgp.cli.common import add_data_args, positive_int
from xhgp.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("resim", help="re-simulate town samples with SUMO (the counterfactual ground truth)")
    resim_sub = p.add_subparsers(dest="resim_command", required=True, metavar="SUBCOMMAND")
    p = resim_sub.add_parser(
        "check",
        help="replay a split's samples with no edit and compare the focal futures with the annotations",
        description="The identity check of re-simulation (docs/resimulation.md): every selected sample of a town "
        "split is re-simulated with no edit (one replay of the recorded run, forked at each sample), its focal "
        "agent's 6 s future converted as the export converts it, and compared with the dataset's annotations. "
        "Prints the largest and mean distance and the seconds per sample; exits 1 if any sample is off by more "
        "than --tolerance.",
    )
    add_data_args(p)
    p.add_argument("--split", default="mini_val", help="prediction split (default mini_val)")
    p.add_argument("--every", type=positive_int, default=1, help="every N-th token of the split (default 1)")
    p.add_argument("--tolerance", type=float, default=0.05, help="metres (default 0.05)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_resim_check)


def cmd_resim_check(args: argparse.Namespace) -> int:
    from xhgp.data.provider import SceneProvider
    from xhgp.resim.resimulate import Resimulator, identity_errors
    from xhgp.synth.resim_bundle import open_bundle

    dataset = SceneProvider(args.dataroot, args.version).dataset(None, None)
    bundle = open_bundle(dataset.nusc.dataroot)
    if bundle is None:
        raise UserError(
            f"{dataset.nusc.dataroot} has no re-simulation folder (xhgp-resim/): only a town written "
            "by `xhgp synth` can be re-simulated"
        )
    tokens = dataset.splits.get(args.split, [])[:: args.every]
    if not tokens:
        raise UserError(f"split {args.split} of {dataset.nusc.dataroot} has no prediction tokens")
    for token in tokens:  # extraction first, so the timing below is the simulation's
        dataset.scene(token)
    start = time.perf_counter()
    with Resimulator(bundle) as resim:
        errors = identity_errors(dataset, bundle, tokens, resim, progress=not args.quiet)
    seconds = time.perf_counter() - start
    worst = max(errors, key=lambda e: e.max_m)
    result = {
        "dataroot": dataset.nusc.dataroot,
        "split": args.split,
        "samples": len(errors),
        "max_error_m": worst.max_m,
        "mean_error_m": sum(e.mean_m for e in errors) / len(errors),
        "worst_token": worst.token,
        "seconds": round(seconds, 2),
        "seconds_per_sample": round(seconds / len(errors), 4),
    }
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(
            f"{len(errors)} samples of {args.split}: focal future off by at most {worst.max_m * 1000:.2f} mm "
            f"(mean {result['mean_error_m'] * 1000:.3f} mm; worst {worst.token}); {seconds:.1f} s, "
            f"{result['seconds_per_sample']:.3f} s per sample"
        )
    return 0 if worst.max_m <= args.tolerance else 1
