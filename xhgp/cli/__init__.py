"""The `xhgp` command line: thin sub-commands over functions you can also call from Python.

One module per command group, each registering its sub-commands: `data` (synth, demo, extract, show),
`model` (train, eval, predict), `explain` (one sample, or eval over a split), `cf` (check, expand, show, run,
study, faithfulness), `resim` (check). Shared options live in `common`.
"""

from __future__ import annotations

import argparse
import os
import sys

from xhgp.allocator import keep_freed_memory
from xhgp.cli import cf, data, explain, model, resim
from xhgp.deferred_imports import defer_heavy_imports
from xhgp.errors import UserError
from xhgp.process_exit import exit_now

EPILOG = """\
Every command that reads data takes --dataroot/--version and defaults to the shipped demo town
(v1.0-mini, unpacked on first use into ~/.cache/xhgp or $XHGP_CACHE). XHGP_THREADS=N sizes the torch
threads of every process a command starts (default: the cores, shared out between a study's workers).
OpenMP threads spin at most GOMP_SPINCOUNT=1000 times before they sleep (set it, or OMP_WAIT_POLICY, to
choose otherwise), so jobs sharing the cores do not slow each other down. Freed memory stays with the
process for reuse (glibc's MALLOC_MMAP_THRESHOLD_ and MALLOC_TRIM_THRESHOLD_; set either, or
GLIBC_TUNABLES, to choose otherwise): a forward then does not page-fault its buffers in again.
"""
__all__ = ["build_parser", "main", "run"]
GROUPS = (data, model, explain, cf, resim)
THREADS_VARIABLE = "XHGP_THREADS"  # torch threads of every process a command starts (default: its cores)
# libgomp (torch's OpenMP) spins ~300,000 times before a waiting thread sleeps; two jobs on the same cores
# then took 1.25-5x one alone. Bounded at 1,000 the pair takes 1.0x and a job alone within noise
# (benchmarks/contention_bench.py, benchmarks/README.md). The user's own GOMP_SPINCOUNT or OMP_WAIT_POLICY wins.
SPIN_COUNT = "1000"


def bound_spinning(environ: dict[str, str]) -> None:
    """Set libgomp's spin bound for this process and its children, unless the user chose a waiting policy.
    Must run before torch is imported (libgomp reads it when it loads)."""
    if "GOMP_SPINCOUNT" not in environ and "OMP_WAIT_POLICY" not in environ:
        environ["GOMP_SPINCOUNT"] = SPIN_COUNT


def build_parser() -> argparse.ArgumentParser:
    """The `xhgp` argument parser with every command group's sub-commands."""
    parser = argparse.ArgumentParser(
        prog="xhgp",
        description="XHGP counterfactual laboratory: explainable heterograph motion prediction on nuScenes-format data.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in GROUPS:
        group.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one `xhgp` command (`argv`, default the process's) and return its exit status: the command's own
    (0, or 1 where it reports failures), 2 for a user error (printed on stderr, one line or one located line
    per problem), 130 when interrupted."""
    parser = build_parser()
    args = parser.parse_args(argv)  # `--help` and usage errors end here, before anything heavy is imported
    bound_spinning(os.environ)
    keep_freed_memory(os.environ)
    defer_heavy_imports()
    threads = os.environ.get(THREADS_VARIABLE)
    if threads:  # before torch is imported, so its pools (and spawned workers') start with this size
        os.environ["OMP_NUM_THREADS"] = threads
    # The command line only writes files: Agg, set for when matplotlib is first imported (a command that
    # draws nothing never pays for importing it); a library user keeps their own backend.
    os.environ["MPLBACKEND"] = "Agg"
    try:
        return args.func(args)
    except UserError as exc:
        from xhgp.problems import ScenarioError

        if isinstance(exc, ScenarioError):
            print(str(exc), file=sys.stderr)  # already located, one line per problem
        else:
            print(f"xhgp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"xhgp {args.command}: interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """The `xhgp` executable (and `python -m xhgp.cli`): `main`, then exit with its status, skipping the
    interpreter's last walk over torch's objects (`xhgp.process_exit`). A library caller of `main` keeps
    its collector as it was."""
    exit_now(main())
