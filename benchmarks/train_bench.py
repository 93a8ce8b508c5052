"""Benchmark XHGP training steps on demo-town graphs, and the batched traversal sampler against a per-graph loop.

    python benchmarks/train_bench.py [--samples 100] [--steps 20]

- training throughput at batch 32 on 2 threads (forward, loss, backward, AdamW step) of the shipped
  checkpoint's configuration with fresh weights, `--samples` traversals per agent as in `configs/town.yaml`;
- sampling and de-duplicating the traversals of one batch: all graphs at once (the model's way) against one
  graph at a time (how the model did it before; kept here as the baseline), as a ratio from this run, at the
  training and the inference sample counts;
- peak memory (max RSS) of the process.
"""

from __future__ import annotations

import argparse
import resource
import time
from dataclasses import replace

import torch
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from timing import timed  # benchmarks/timing.py
from torch_geometric.loader import DataLoader

from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.graph import build_heterograph
from xhgp.graph_schema import LANE, PROX, SUCC
from xhgp.inference.predict import forward_pass
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.model.sampler import option_table, sample_traversals, unique_traversals
from xhgp.model.streams import SampleStreams
from xhgp.model.xhgp import XHGP, training_loss


def per_graph_sampling(init, lane_batch, num_graphs, dest, prob, samples, max_steps, generator):
    """The baseline: one graph at a time, then `torch.unique(dim=0)` per graph."""
    out = []
    for b in range(num_graphs):
        starts = torch.nonzero(init & (lane_batch == b)).flatten()
        if starts.numel() == 0:
            starts = torch.nonzero(lane_batch == b).flatten()[:1]
        seq = torch.full((samples, max_steps), -1, dtype=torch.long)
        current = starts[torch.randint(len(starts), (samples,), generator=generator)]
        alive = torch.ones(samples, dtype=torch.bool)
        for t in range(max_steps):
            seq[alive, t] = current[alive]
            choice = torch.multinomial(prob[current] + 1e-12, 1, generator=generator).squeeze(1)
            nxt = dest[current, choice]
            alive = alive & (nxt >= 0)
            current = torch.where(alive, nxt, current)
            if not alive.any():
                break
        out.append(torch.unique(seq, dim=0, return_inverse=True, return_counts=True))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=100, help="traversals sampled per agent in training")
    parser.add_argument("--steps", type=int, default=20, help="training steps to time")
    args = parser.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(2)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::5][:128]
    graphs = [build_heterograph(extractor.scene(t)) for t in tokens]
    batches = list(DataLoader(graphs, batch_size=32))

    config = replace(load_checkpoint(SHIPPED_CHECKPOINT)[0].config, samples_train=args.samples)
    print(f"configuration of {SHIPPED_CHECKPOINT.name}, fresh weights: {config}")
    model = XHGP(config).train()
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(0)

    def step(batch) -> None:
        loss, _ = training_loss(model(batch, generator), batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    step(batches[0])
    t0 = time.perf_counter()
    for i in range(args.steps):
        step(batches[i % len(batches)])
    dt = time.perf_counter() - t0
    print(f"training, batch 32, 2 threads, {args.samples} traversals: {args.steps * 32 / dt:.0f} samples/s")

    batch = batches[0]
    out = forward_pass(model, batch, [0] * len(batch.token), batch.token, samples=10)
    edges = torch.cat([batch[SUCC].edge_index, batch[PROX].edge_index], 1)
    dest, prob = option_table(batch[LANE].num_nodes, edges, out.edge_log_p, out.goal_log_p)
    init, lane_batch = batch[LANE].init, batch[LANE].batch
    for samples in (args.samples, 1000):

        def batched(samples=samples):
            seq, _ = sample_traversals(
                init, lane_batch, 32, dest, prob, samples, 15, SampleStreams.for_tokens(0, batch.token)
            )
            unique_traversals(seq)

        def looped(samples=samples):
            per_graph_sampling(
                init, lane_batch, 32, dest, prob, samples, 15, torch.Generator().manual_seed(0)
            )

        ours, theirs = timed(batched, 5, warmup=True), timed(looped, 5, warmup=True)
        print(
            f"sample + de-duplicate 32 x {samples} traversals: batched {ours * 1000:.1f} ms, per graph "
            f"{theirs * 1000:.1f} ms, ratio {theirs / ours:.1f}x"
        )
    print(f"max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
