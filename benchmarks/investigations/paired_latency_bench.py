"""Batch-1 latency of two checkouts, interleaved sample by sample, for a noisy machine.

    python benchmarks/investigations/paired_latency_bench.py --tree /tmp/before --tree /tmp/after [--rounds 3]

Two warm worker processes (one per tree: `PYTHONPATH=TREE`, this script in worker mode) each hold the
demo samples' prebuilt graphs, the shipped checkpoint and untrained weights of its configuration; the
driver asks them in turn for the same batch-1 prediction (`predict_samples`, one thread), swapping which
goes first every sample. A host whose speed drifts between minutes (this project's shared machines: the
same figure 1.5-2x apart in consecutive runs) slows both alike, so the median of the per-sample ratios is
far steadier than two medians taken minutes apart. Prints, per weights: each tree's median ms and the
median of first / second (above 1: the second tree is faster). The workers start in `/` (a child started
in a checkout's root would import that checkout whatever PYTHONPATH says), and each reports the `xhgp` it
imported: a tree that is not the one asked for stops the run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

SAMPLES = 31
WEIGHTS = ("trained", "untrained")


def worker() -> None:
    """Serve `INDEX WEIGHTS` lines from stdin with the ms of that batch-1 prediction."""
    import torch
    from nuscenes.eval.prediction.splits import get_prediction_challenge_split

    from xhgp.allocator import keep_freed_memory
    from xhgp.data.dataset import open_nuscenes
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.graph import build_heterograph
    from xhgp.inference import InferenceInput, predict_samples
    from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
    from xhgp.model.xhgp import XHGP

    keep_freed_memory(os.environ)  # as the command line runs
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::20][:SAMPLES]
    inputs = [InferenceInput(s, build_heterograph(s)) for s in map(extractor.scene, tokens)]
    shipped, _ = load_checkpoint(SHIPPED_CHECKPOINT)
    torch.manual_seed(0)
    models = {"trained": shipped, "untrained": XHGP(shipped.config).eval()}
    torch.set_num_threads(1)
    for model in models.values():  # warm-up
        for i in range(3):
            predict_samples(model, [inputs[i]], seed=i, batch_size=1)
    import xhgp

    print("ready", os.path.dirname(os.path.dirname(os.path.abspath(xhgp.__file__))), flush=True)
    for line in sys.stdin:
        index, weights = line.split()
        t0 = time.perf_counter()
        predict_samples(models[weights], [inputs[int(index)]], seed=int(index), batch_size=1)
        print(f"{(time.perf_counter() - t0) * 1000:.4f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--tree", action="append", required=True, help="a checkout (give exactly two)")
    parser.add_argument("--rounds", type=int, default=3, help="passes over the demo samples per weights")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker()
        return
    if len(args.tree) != 2:
        parser.error("give --tree twice: the two checkouts to compare")
    for tree in args.tree:  # else the worker would silently import the installed checkout instead
        if not os.path.isfile(os.path.join(tree, "xhgp", "__init__.py")):
            parser.error(f"--tree {tree}: not a checkout of this project (no xhgp/__init__.py there)")
    workers = [  # one per --tree, by position (a tree given twice gets two workers: an A/A check)
        subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), "--worker", "--tree", tree],
            env={**os.environ, "PYTHONPATH": os.path.abspath(tree)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd="/",
        )
        for tree in args.tree
    ]
    for tree, process in zip(args.tree, workers, strict=True):
        reply = process.stdout.readline().split(maxsplit=1)
        if not reply or reply[0] != "ready":
            sys.exit(f"the worker for {tree} did not start (run it alone to see why)")
        if os.path.realpath(reply[1].strip()) != os.path.realpath(tree):
            sys.exit(f"the worker for {tree} imported xhgp from {reply[1].strip()}, not from that tree")
    times = {(k, w): [] for k in (0, 1) for w in WEIGHTS}
    ratios = {w: [] for w in WEIGHTS}
    for round_ in range(args.rounds):
        for weights in WEIGHTS:
            for index in range(SAMPLES):
                ms = [0.0, 0.0]
                for k in (0, 1) if (index + round_) % 2 == 0 else (1, 0):
                    workers[k].stdin.write(f"{index} {weights}\n")
                    workers[k].stdin.flush()
                    ms[k] = float(workers[k].stdout.readline())
                    times[k, weights].append(ms[k])
                ratios[weights].append(ms[0] / ms[1])
    for process in workers:
        process.stdin.close()
        process.wait()
    first, second = args.tree
    for weights in WEIGHTS:
        print(
            f"{weights} weights, batch 1: {first} {statistics.median(times[0, weights]):.2f} ms, "
            f"{second} {statistics.median(times[1, weights]):.2f} ms; median of the per-sample "
            f"ratios first / second {statistics.median(ratios[weights]):.3f} (n={len(ratios[weights])})"
        )


if __name__ == "__main__":
    main()
