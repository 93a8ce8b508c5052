"""Benchmark XHGP inference (the shipped checkpoint: its configuration and weights) on demo-town graphs,
through the one inference path (`xhgp.inference.predict_samples`: per-sample random streams, typed
Predictions keyed by stable ids).

    python benchmarks/model_bench.py [--samples 1000]

- latency per sample at batch 1 on one thread (median over 30 samples), 1000 traversals and clustering;
- throughput at batch 32 on 2 threads, for the raw forward and for `predict_samples` (forward + typed
  Predictions);
- the batched torch k-means against sklearn's KMeans run once per sample on the same inputs (the
  reference's approach), as a ratio measured in this run;
- peak memory (max RSS) of the process.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import numpy as np
import torch
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from torch_geometric.loader import DataLoader

from xhgp.allocator import keep_freed_memory
from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.graph import build_heterograph
from xhgp.inference import predict_samples
from xhgp.inference.predict import forward_pass
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.model.kmeans import kmeans


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=1000, help="traversals sampled per agent")
    args = parser.parse_args()
    keep_freed_memory(os.environ)  # as the command line runs (GLIBC_TUNABLES= keeps glibc's defaults)
    torch.manual_seed(0)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::20][:64]
    scenes = [extractor.scene(t) for t in tokens]
    graphs = [build_heterograph(s) for s in scenes]
    model, _ = load_checkpoint(SHIPPED_CHECKPOINT)
    print(f"configuration of {SHIPPED_CHECKPOINT.name}: {model.config}")
    print(f"model parameters: {sum(p.numel() for p in model.parameters())}")

    torch.set_num_threads(1)
    latencies = []
    for i, scene in enumerate(scenes[:31]):
        t0 = time.perf_counter()
        predict_samples(model, [scene], seed=i, samples=args.samples, batch_size=1)
        if i:  # the first call warms up
            latencies.append(time.perf_counter() - t0)
    print(
        f"batch 1, 1 thread, {args.samples} traversals: median {statistics.median(latencies) * 1000:.1f} ms/sample "
        f"(p90 {np.percentile(latencies, 90) * 1000:.1f} ms)"
    )

    torch.set_num_threads(2)
    batch = next(iter(DataLoader(graphs[:32], batch_size=32)))
    runs = 3
    with torch.no_grad():
        forward_pass(model, batch, [0] * 32, batch.token, args.samples)
        t0 = time.perf_counter()
        for r in range(runs):
            forward_pass(model, batch, [r] * 32, batch.token, args.samples)
    dt = (time.perf_counter() - t0) / runs
    print(
        f"batch 32, 2 threads, {args.samples} traversals, forward: {32 / dt:.0f} samples/s ({dt / 32 * 1000:.1f} ms/sample)"
    )
    t0 = time.perf_counter()
    for r in range(runs):
        predict_samples(model, scenes[:32], seed=r, samples=args.samples, batch_size=32)
    dt = (time.perf_counter() - t0) / runs
    print(f"batch 32, 2 threads, {args.samples} traversals, predict_samples: {32 / dt:.0f} samples/s")

    from sklearn.cluster import KMeans

    g = torch.Generator().manual_seed(0)
    points = torch.randn(32, args.samples, 8, generator=g) * 5
    t0 = time.perf_counter()
    kmeans(points, 10, 15, torch.rand(32, 10, generator=g))
    ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    for b in range(32):
        KMeans(10, n_init=1, max_iter=100, init="random", random_state=0).fit(points[b].numpy())
    theirs = time.perf_counter() - t0
    print(
        f"k-means of 32 x {args.samples} points (8-D, K=10): torch batched {ours * 1000:.0f} ms, "
        f"sklearn per sample {theirs * 1000:.0f} ms, ratio {theirs / ours:.1f}x"
    )
    print(f"max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
