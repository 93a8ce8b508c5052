"""Where a batch-1 prediction's time goes, and how much of it does not depend on the sampling (issue 21).

    python benchmarks/investigations/latency_floor_bench.py [--samples 31] [--rounds 2]

- per stage of one batch-1 `predict_samples` (the shipped checkpoint, prebuilt demo graphs, one thread):
  its wall time under the profiler (the stages it calls included) and the top-level ATen calls made in it
  and in no stage inside it (views included);
- the batch-1 latency (median over the samples, no profiler) with the shipped configuration and with
  fewer traversals and fewer Lloyd steps: settings that change the predictions, measured only to show how
  much of the latency the sampling and the clustering hold. The part left at 100 traversals and 5 Lloyd
  steps is the encoders, the attention layers, the policy, collation and the typed Predictions.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import functools
import os
import statistics
import time

import torch
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from torch.profiler import ProfilerActivity, profile, record_function

import xhgp.inference.predict as predict_module
import xhgp.model.xhgp as xhgp_module
from xhgp.allocator import keep_freed_memory
from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.graph import build_heterograph
from xhgp.inference import InferenceInput, predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint

STAGES = (  # (owner, function, label); an ATen call counts in the innermost stage it runs in
    (xhgp_module.XHGP, "encode_nodes", "GRU encoders"),
    (xhgp_module.XHGP, "encode", "encoders and attention layers"),
    (xhgp_module.XHGP, "encode_batch", "encoders, layers and traversal policy"),
    (xhgp_module, "option_table", "option table"),
    (xhgp_module, "sample_traversals", "sampling"),
    (xhgp_module, "unique_traversals", "distinct traversals"),
    (xhgp_module.XHGP, "decode", "path attention and decoder"),
    (xhgp_module, "cluster_modes", "k-means"),
    (xhgp_module.XHGP, "forward", "forward"),
    (predict_module, "batch_graphs", "collation"),
    (predict_module, "_split", "typed Predictions"),
    (predict_module, "check_inputs", "input checks"),
)
PREFIX = "stage:"
SETTINGS = ((1000, None), (250, None), (1000, 5), (100, 5))  # (traversals, Lloyd steps; None: the config's)


def _labelled(function, label: str):
    @functools.wraps(function)
    def call(*args, **kwargs):
        with record_function(PREFIX + label):
            return function(*args, **kwargs)

    return call


def stage_table(model, inputs: list[InferenceInput]) -> None:
    """Profile batch-1 predictions of `inputs` and print each stage's wall time and ATen calls per sample."""
    originals = [(owner, name, getattr(owner, name)) for owner, name, _ in STAGES]
    for (owner, name, label), (_, _, function) in zip(STAGES, originals, strict=True):
        setattr(owner, name, _labelled(function, label))
    try:
        predict_samples(model, inputs[:2], seed=0, batch_size=1)  # warm-up
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for i, item in enumerate(inputs):
                with record_function(PREFIX + "whole prediction"):
                    predict_samples(model, [item], seed=i, batch_size=1)
    finally:
        for owner, name, function in originals:
            setattr(owner, name, function)
    calls, wall = collections.Counter(), collections.Counter()
    for event in prof.events():
        if event.name.startswith(PREFIX):
            wall[event.name[len(PREFIX) :]] += event.cpu_time_total
            continue
        parent = event.cpu_parent
        if not event.name.startswith("aten::") or (parent is not None and parent.name.startswith("aten::")):
            continue
        while parent is not None and not parent.name.startswith(PREFIX):
            parent = parent.cpu_parent
        calls[parent.name[len(PREFIX) :] if parent else "outside"] += 1
    n = len(inputs)
    print(
        "| stage | wall under the profiler, ms (stages inside it included) | its own top-level ATen calls |"
    )
    print("|---|---|---|")
    for label in ("whole prediction", *(label for _, _, label in STAGES)):
        print(f"| {label} | {wall[label] / n / 1000:.2f} | {calls[label] / n:.0f} |")
    print(f"| all | | {sum(calls.values()) / n:.0f} |")


def latency(model, inputs: list[InferenceInput], traversals: int) -> float:
    """Median ms of a batch-1 prediction (the first call warms up)."""
    times = []
    for i, item in enumerate(inputs):
        t0 = time.perf_counter()
        predict_samples(model, [item], seed=i, samples=traversals, batch_size=1)
        times.append(time.perf_counter() - t0)
    return statistics.median(times[1:]) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=31, help="demo prediction samples")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of the latency settings, alternated")
    args = parser.parse_args()
    keep_freed_memory(os.environ)  # as the command line runs
    torch.set_num_threads(1)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::20][: args.samples]
    inputs = [InferenceInput(s, build_heterograph(s)) for s in map(extractor.scene, tokens)]
    model, _ = load_checkpoint(SHIPPED_CHECKPOINT)
    print(f"{SHIPPED_CHECKPOINT.name}, {len(inputs)} demo samples, batch 1, one thread")
    stage_table(model, inputs[:10])
    shipped = model.config
    for round_ in range(args.rounds):
        for traversals, steps in SETTINGS:
            model.config = dataclasses.replace(shipped, kmeans_iterations=steps or shipped.kmeans_iterations)
            ms = latency(model, inputs, traversals)
            print(
                f"round {round_ + 1}: {traversals:4d} traversals, at most {model.config.kmeans_iterations:2d} "
                f"Lloyd steps: {ms:.1f} ms/sample"
            )
    model.config = shipped


if __name__ == "__main__":
    main()
