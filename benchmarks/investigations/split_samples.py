"""The investigations' one way to name checkpoints and the samples of a split (imported by the scripts
beside it, which run as `python benchmarks/investigations/X.py`)."""

from __future__ import annotations

import argparse

from xhgp.data.provider import SceneProvider


def split_arguments(description: str) -> argparse.ArgumentParser:
    """A parser with --checkpoint (repeatable), --dataroot, --split and --every."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--checkpoint", action="append", required=True)
    parser.add_argument("--dataroot", default=None)
    parser.add_argument("--split", default="val")
    parser.add_argument("--every", type=int, default=4, help="every n-th sample of the split")
    return parser


def split_scenes(args: argparse.Namespace) -> list:
    """The Scenes of every `args.every`-th sample of `args.split` of `args.dataroot` (None: the demo town)."""
    dataset = SceneProvider().dataset(args.dataroot, None)
    return [dataset.scene(t) for t in dataset.splits[args.split][:: args.every]]
