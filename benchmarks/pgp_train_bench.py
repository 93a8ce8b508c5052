"""A training step of XHGP against the reference PGP code's, side by side in one process, on the same demo
graphs at batch 32 with 1000 traversals each (PGP's published setting), alternated round by round:

    git clone https://github.com/nachiket92/PGP /tmp/PGP     # the reference code (MIT), not part of this repo
    pip install positional-encodings==4.0.0                  # its one extra dependency
    python benchmarks/pgp_train_bench.py --pgp /tmp/PGP [--rounds 3] [--steps 6]

PGP's step is its trainer's (`train_eval/trainer.py`): forward in training mode (1000 sampled traversals,
the LVM decoder, clustering into 10 modes), its losses (`min_ade_k` with k = 10, plus 0.5 x `pi_bc`),
backward, gradients clipped at 10, AdamW. Its inputs are the demo Scenes converted as `pgp_bench.py` does,
with the ground truth its graph dataset gives (the focal future, and the visited edges of the recorded
traversal as `evf_gt`), stacked before the clock starts. XHGP's step is `benchmarks/train_bench.py`'s
(forward, `training_loss`, backward, fused AdamW) with the shipped configuration's fresh weights at
`samples_train` 1000, batched by PyG beforehand. Both on 2 threads; samples/s per round and the ratio.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from pgp_bench import _sizes, pgp_batch, pgp_inputs, pgp_model  # benchmarks/pgp_bench.py
from torch_geometric.loader import DataLoader

from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.data.scene import Scene
from xhgp.graph import build_heterograph
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.model.xhgp import XHGP, training_loss

BATCH = 32
TRAVERSALS = 1000


def visited_edges(scene: Scene, sample: dict) -> np.ndarray:
    """PGP's `evf_gt` of one sample: 1 on each edge of its look-up table the recorded traversal walked, and
    on the goal edge of the node it ends on."""
    s_next, kinds = sample["map"]["s_next"], sample["map"]["edge_type"]
    evf = np.zeros_like(s_next)
    for a, b in scene.traversal.edges:
        for j in range(s_next.shape[1] - 1):
            if kinds[a, j] in (1, 2) and s_next[a, j] == b:
                evf[a, j] = 1
                break
    if scene.traversal.node_sequence:
        evf[scene.traversal.node_sequence[-1], -1] = 1
    return evf


def _pgp_batches(scenes: list[Scene], samples: list[dict]) -> list[tuple[dict, dict]]:
    """(PGP's inputs, its ground truth) per batch of BATCH samples."""
    out = []
    for start in range(0, len(scenes), BATCH):
        part = slice(start, start + BATCH)
        truth = {
            "traj": torch.as_tensor(np.stack([s.focal.future for s in scenes[part]]), dtype=torch.float32),
            "evf_gt": torch.as_tensor(
                np.stack([visited_edges(s, p) for s, p in zip(scenes[part], samples[part], strict=True)]),
                dtype=torch.float32,
            ),
        }
        out.append((pgp_batch(samples[part]), truth))
    return out


def _pgp_step(checkout: Path, batches: list[tuple[dict, dict]]):
    """PGP's trainer step on batch i (its model of the published config, fresh weights)."""
    import sys

    sys.path.insert(0, str(checkout))
    from metrics.min_ade import MinADEK
    from metrics.pi_bc import PiBehaviorCloning

    torch.manual_seed(0)
    pgp = pgp_model(checkout).train()
    optimiser = torch.optim.AdamW(pgp.parameters(), lr=1e-3)
    min_ade, pi_bc = MinADEK({"k": 10}), PiBehaviorCloning({"dummy": 0})

    def step(i: int) -> None:
        batch, truth = batches[i % len(batches)]
        out = pgp(batch)
        loss = min_ade.compute(out, truth) + 0.5 * pi_bc.compute(out, truth)
        optimiser.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(pgp.parameters(), 10)
        optimiser.step()

    return step


def _xhgp_step(batches: list):
    """XHGP's training step on batch i (the shipped configuration, fresh weights, 1000 traversals)."""
    config = replace(load_checkpoint(SHIPPED_CHECKPOINT)[0].config, samples_train=TRAVERSALS)
    torch.manual_seed(0)
    xhgp = XHGP(config).train()
    optimiser = torch.optim.AdamW(xhgp.parameters(), lr=1e-3, fused=True)
    generator = torch.Generator().manual_seed(0)

    def step(i: int) -> None:
        batch = batches[i % len(batches)]
        loss, _ = training_loss(xhgp(batch, generator), batch)
        optimiser.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(xhgp.parameters(), 10)
        optimiser.step()

    return step


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--pgp", type=Path, required=True, help="a checkout of github.com/nachiket92/PGP")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=6, help="training steps per model and round")
    args = parser.parse_args()
    torch.set_num_threads(2)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::5][: 2 * BATCH]
    scenes = [extractor.scene(t) for t in tokens]
    sizes = _sizes(scenes)
    samples = [pgp_inputs(s, sizes) for s in scenes]
    pgp_batches = _pgp_batches(scenes, samples)
    xhgp_batches = list(DataLoader([build_heterograph(s) for s in scenes], batch_size=BATCH))

    pgp_step = _pgp_step(args.pgp.resolve(), pgp_batches)
    xhgp_step = _xhgp_step(xhgp_batches)

    pgp_step(0)  # warm both
    xhgp_step(0)
    print(
        f"{len(scenes)} demo mini_train samples, batch {BATCH}, {TRAVERSALS} traversals, 2 threads; PGP padding {sizes}"
    )
    ratios = []
    for r in range(args.rounds):
        rates = {}
        for name, step in (("PGP", pgp_step), ("XHGP", xhgp_step)):
            t0 = time.perf_counter()
            for i in range(args.steps):
                step(i)
            rates[name] = args.steps * BATCH / (time.perf_counter() - t0)
        ratios.append(rates["XHGP"] / rates["PGP"])
        print(
            f"round {r + 1}: PGP {rates['PGP']:.1f} samples/s ({rates['PGP'] / 2:.1f} per core), XHGP "
            f"{rates['XHGP']:.1f} ({rates['XHGP'] / 2:.1f} per core), XHGP / PGP {ratios[-1]:.2f}"
        )
    print(f"median XHGP / PGP: {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
