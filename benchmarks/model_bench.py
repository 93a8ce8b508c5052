"""Benchmark XHGP inference (the shipped checkpoint: its configuration and weights) on demo-town graphs.

    python benchmarks/model_bench.py [--samples 1000]

- latency per sample at batch 1 on one thread (median over 30 samples), 1000 traversals and clustering;
- throughput at batch 32 on 2 threads;
- the batched torch k-means against sklearn's KMeans run once per sample on the same inputs (the
  reference's approach), as a ratio measured in this run;
- peak memory (max RSS) of the process.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

import numpy as np
import torch
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from torch_geometric.loader import DataLoader

from xhgp.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.graph import build_heterograph
from xhgp.model.kmeans import kmeans


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=1000, help="traversals sampled per agent")
    args = parser.parse_args()
    torch.manual_seed(0)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::20][:64]
    graphs = [build_heterograph(extractor.scene(t)) for t in tokens]
    model, _ = load_checkpoint(SHIPPED_CHECKPOINT)
    print(f"configuration of {SHIPPED_CHECKPOINT.name}: {model.config}")
    print(f"model parameters: {sum(p.numel() for p in model.parameters())}")

    torch.set_num_threads(1)
    latencies = []
    with torch.no_grad():
        for i, g in enumerate(graphs[:31]):
            batch = next(iter(DataLoader([g], batch_size=1)))
            t0 = time.perf_counter()
            model(batch, torch.Generator().manual_seed(i), samples=args.samples)
            if i:  # the first call warms up
                latencies.append(time.perf_counter() - t0)
    print(f"batch 1, 1 thread, {args.samples} traversals: median {statistics.median(latencies) * 1000:.1f} ms/sample "
          f"(p90 {np.percentile(latencies, 90) * 1000:.1f} ms)")  # fmt: skip

    torch.set_num_threads(2)
    batch = next(iter(DataLoader(graphs[:32], batch_size=32)))
    with torch.no_grad():
        model(batch, torch.Generator().manual_seed(0), samples=args.samples)
        t0 = time.perf_counter()
        runs = 3
        for r in range(runs):
            model(batch, torch.Generator().manual_seed(r), samples=args.samples)
    dt = (time.perf_counter() - t0) / runs
    print(
        f"batch 32, 2 threads, {args.samples} traversals: {32 / dt:.0f} samples/s ({dt / 32 * 1000:.1f} ms/sample)"
    )

    from sklearn.cluster import KMeans

    g = torch.Generator().manual_seed(0)
    points = torch.randn(32, args.samples, 8, generator=g) * 5
    t0 = time.perf_counter()
    kmeans(points, 10, 15, g)
    ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    for b in range(32):
        KMeans(10, n_init=1, max_iter=100, init="random", random_state=0).fit(points[b].numpy())
    theirs = time.perf_counter() - t0
    print(f"k-means of 32 x {args.samples} points (8-D, K=10): torch batched {ours * 1000:.0f} ms, "
          f"sklearn per sample {theirs * 1000:.0f} ms, ratio {theirs / ours:.1f}x")  # fmt: skip
    print(f"max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
