"""Benchmark the explanation methods with the shipped checkpoint on demo samples (mini_val, 2 threads).

    python benchmarks/explain_bench.py [--samples 12]

- seconds per explanation for attention, GNNExplainer (50 epochs, one copy per size coefficient of
  its ladder, batched) and Integrated
  Gradients (32 steps), median and max over the samples, next to one `predict_samples` call on the same
  sample (the baseline of this run);
- what the frozen decoder buys: one GNNExplainer step (masked forward of the target + backward) against one
  full forward of the model on the same graph (sampling, decoding 1000 samples, clustering);
- GNNExplainer with the ladder's copies batched in one forward against the same copies run one after another;
- peak memory (max RSS).
"""

from __future__ import annotations

import argparse
import resource
import statistics

import torch
from timing import timed  # benchmarks/timing.py
from torch_geometric.data import Batch

from xhgp.data.cache import load_scenes
from xhgp.data.dataset import open_nuscenes
from xhgp.explain import METHODS, FrozenSample, Target, explain_frozen
from xhgp.explain.gnn_explainer import EDGE_SIZES, gnn_explainer_edges
from xhgp.graph import build_heterograph
from xhgp.inference import predict_samples
from xhgp.inference.predict import forward_pass
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=12, help="demo samples to explain")
    args = parser.parse_args()
    torch.set_num_threads(2)
    model, _ = load_checkpoint(SHIPPED_CHECKPOINT)
    scenes = load_scenes(open_nuscenes(), "mini_val", progress=False)
    scenes = scenes[:: max(1, len(scenes) // args.samples)][: args.samples]
    graphs = [build_heterograph(s) for s in scenes]
    edges = [sum(g[et].edge_index.shape[1] for et in g.edge_types) for g in graphs]
    print(
        f"{len(scenes)} mini_val samples, {min(edges)}-{max(edges)} edges per graph, "
        f"{model.config.samples_eval} samples per prediction"
    )

    predict = [timed(lambda s=s: predict_samples(model, [s])) for s in scenes]
    rows = {"predict_samples (baseline)": predict}
    frozen = [FrozenSample.of(model, s, g) for s, g in zip(scenes, graphs, strict=True)]
    for method in METHODS:
        rows[method] = [explain_frozen(f, method, "best").seconds for f in frozen]
    print("\n| | median s | max s | x predict |")
    print("|---|---|---|---|")
    base = statistics.median(predict)
    for name, values in rows.items():
        print(
            f"| {name} | {statistics.median(values):.3f} | {max(values):.3f} | {statistics.median(values) / base:.1f} |"
        )

    f = frozen[0]
    target = Target.parse("best", f)
    copies = len(EDGE_SIZES)
    replicas = target.replicate(f, copies)
    weights = {et: torch.full((copies * n,), 0.7, requires_grad=True) for et, n in f.edge_counts.items()}

    def mask_step():
        target.evaluate(f, replicas, weights).sum().backward()

    batch = Batch.from_data_list([f.graph])

    def full_forward():
        forward_pass(model, batch, [0], [f.scene.token])

    step, full = timed(mask_step, 20), timed(full_forward, 10)
    print(
        f"\none GNNExplainer step ({copies} copies, forward + backward) {step * 1e3:.1f} ms; one full forward "
        f"(1 graph, no gradient) {full * 1e3:.1f} ms: ratio {full / step:.1f}"
    )
    batched = timed(lambda: gnn_explainer_edges(f, target))
    serial = timed(lambda: [gnn_explainer_edges(f, target, edge_sizes=(c,)) for c in EDGE_SIZES])
    print(
        f"GNNExplainer, {copies} copies batched {batched:.2f} s vs one after another {serial:.2f} s: "
        f"{serial / batched:.2f}x"
    )
    print(f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
