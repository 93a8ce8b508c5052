"""Batch-32 inference of two checkpoints on the same demo-town Scenes, alternated in one run: samples/s of
`predict_samples` (forward, clustering, typed Predictions) for each, and the ratio candidate / baseline.

    python benchmarks/decoder_speed_bench.py --candidate outputs/car-following-leader-motion-16/best.pt

The baseline defaults to the shipped default checkpoint (the paper's decoder); the goal for a new decoder
is a candidate at >= 0.8x its samples/s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from xhgp.data.provider import SceneProvider
from xhgp.inference import predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint, resolve_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--candidate", required=True, help="checkpoint file or name")
    parser.add_argument("--baseline", default=str(SHIPPED_CHECKPOINT), help="checkpoint file or name")
    parser.add_argument("--scenes", type=int, default=128, help="demo mini_val samples predicted per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    torch.set_num_threads(2)
    dataset = SceneProvider().dataset()
    tokens = sorted(dataset.splits["mini_val"])[: args.scenes]
    scenes = [dataset.scene(t) for t in tokens]
    models = {
        name: load_checkpoint(resolve_checkpoint(path))[0].eval()
        for name, path in (("baseline", args.baseline), ("candidate", args.candidate))
    }
    for model in models.values():  # warm-up: allocations, lazy imports
        predict_samples(model, scenes[:32], seed=0, batch_size=32)
    rates: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.rounds):
        for name, model in models.items():
            start = time.perf_counter()
            predict_samples(model, scenes, seed=0, batch_size=32)
            rates[name].append(len(scenes) / (time.perf_counter() - start))
    for name, path in (("baseline", args.baseline), ("candidate", args.candidate)):
        values = ", ".join(f"{r:.0f}" for r in rates[name])
        print(f"{name:9s} {path}: {statistics.median(rates[name]):.0f} samples/s (rounds {values})")
    ratio = statistics.median(rates["candidate"]) / statistics.median(rates["baseline"])
    print(f"candidate / baseline: {ratio:.2f}x")


if __name__ == "__main__":
    main()
