"""Options shared by the sub-commands, defined once, and small helpers of the command line."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from xhgp.errors import UserError
from xhgp.names import DEFAULT_CHECKPOINT_NAME

if TYPE_CHECKING:
    from nuscenes import NuScenes


def _whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def non_negative_int(text: str) -> int:
    """An argparse type: a whole number >= 0 (a seed, a count that may be zero)."""
    value = _whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {value}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1 (workers, a limit, a stride)."""
    value = _whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (a width, a tolerance)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a whole number from `low` to `high`."""

    def parse(text: str) -> int:
        value = _whole_number(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number from {low} to {high}, got {value}")
        return value

    return parse


def add_data_args(p: argparse.ArgumentParser) -> None:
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


def add_token_arg(p: argparse.ArgumentParser, default_help: str = "a moving vehicle of the demo") -> None:
    p.add_argument(
        "--token", default=None, help=f"prediction token INSTANCE_SAMPLE (default: {default_help})"
    )


def add_checkpoint_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--checkpoint",
        type=Path,
        default=None,
        help=f"a checkpoint file, or the name of a shipped one (MODEL.md; default: {DEFAULT_CHECKPOINT_NAME})",
    )


PREDICTOR_HELP = (
    "what predicts (repeatable; each gets its own reports and a column of the matrix): a checkpoint "
    f"file, a shipped checkpoint's name ({DEFAULT_CHECKPOINT_NAME}, xhgp-town), physics:cv, physics:oracle, "
    "module:callable (a "
    "user's model, docs/predictors.md) or an entry point of the group xhgp.predictors; default: the "
    "shipped checkpoint"
)


def add_predictor_args(p: argparse.ArgumentParser) -> None:
    """--predictor SPEC (repeatable) and --checkpoint (the same as one --predictor, given first)."""
    add_checkpoint_arg(p)
    p.add_argument("--predictor", action="append", default=[], metavar="SPEC", help=PREDICTOR_HELP)


def predictor_specs(args: argparse.Namespace) -> list[str]:
    """The SPECs of --checkpoint and --predictor, in that order (empty: the shipped checkpoint)."""
    return ([str(args.checkpoint)] if args.checkpoint is not None else []) + list(args.predictor)


def add_seed_arg(p: argparse.ArgumentParser, default: int | None = 0, what: str = "") -> None:
    p.add_argument(
        "--seed",
        type=non_negative_int,
        default=default,
        help=what
        or "run seed of the model's sampling: each sample's random stream is seeded by (seed, sample token)",
    )


def add_out_arg(p: argparse.ArgumentParser, default: Path | None, what: str) -> None:
    shown = f" (default {default})" if default is not None else ""
    p.add_argument("--out", type=Path, default=default, help=f"{what}{shown}")


def add_quiet_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def check_token(nusc: NuScenes, token: str) -> tuple[str, str]:
    """(instance, sample) of a prediction token of this dataset, or one clear error."""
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
