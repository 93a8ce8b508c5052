"""Where a training step's time goes, on the real training path of a config (its packed split, loader, flips
and perception augmentation), per part:

    python benchmarks/train_profile.py [--config configs/town.yaml] [--steps 30]

Parts: the data loader (a batch of 32 out of the packed split), flip and perception
augmentation, the encoders (GRUs and the heterograph attention), the policy's option table, traversal
sampling and de-duplication, the decoder (path attention and the latent MLP), k-means into modes, the
losses, the backward pass and the AdamW step. Each forward part is timed by wrapping the model's own
functions (nothing in the library is changed); the backward counts as one part. Two threads, as in
training on this machine; the figures are ms a step and their share of the whole.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import torch
from torch_geometric.loader import DataLoader

import xhgp.model.xhgp as model_module
from xhgp.data.dataset import open_nuscenes
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.model.xhgp import XHGP, training_loss
from xhgp.packed_batches import PackedSource, PackedTrainingSet
from xhgp.packed_graphs import load_split
from xhgp.training.augment import augment_perception, flip_horizontal
from xhgp.training.config import load_train_config

SECONDS: dict[str, float] = defaultdict(float)


def timed_part(name: str, fn):
    """fn, adding its wall time to SECONDS[name]."""

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            SECONDS[name] += time.perf_counter() - t0

    return wrapper


def instrument(model: XHGP) -> None:
    """Wrap the forward's parts (module functions the forward calls by name, and the model's methods)."""
    for name, part in (
        ("option_table", "policy option table"),
        ("sample_traversals", "traversal sampling"),
        ("unique_traversals", "de-duplication"),
        ("cluster_modes", "k-means into modes"),
    ):
        setattr(model_module, name, timed_part(part, getattr(model_module, name)))
    model.encode_batch = timed_part("encoders + attention + policy", model.encode_batch)
    model.decode_with_leaders = timed_part("decoder (path attention, MLP)", model.decode_with_leaders)


def timed_steps(cfg, loader, init: str | None, steps: int) -> float:
    """Seconds of `steps` training steps after 3 untimed ones, each part added to SECONDS."""
    model = (load_checkpoint(resolve_checkpoint(init))[0] if init else XHGP(cfg.model)).train()
    instrument(model)
    optimiser = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    generator = torch.Generator().manual_seed(cfg.seed)
    batches = iter(loader)
    warmup = 3
    for step in range(warmup + steps):
        if step == warmup:
            SECONDS.clear()
            start = time.perf_counter()
        t0 = time.perf_counter()
        batch = next(batches)
        SECONDS["data loader (a batch out of the packed split)"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        batch = flip_horizontal(batch, cfg.flip_probability, generator)
        batch = augment_perception(batch, cfg.augment, generator)
        SECONDS["flip + perception augmentation"] += time.perf_counter() - t0
        out = model(batch, generator)
        t0 = time.perf_counter()
        loss, _ = training_loss(out, batch, cfg.bc_weight, cfg.interaction_weight)
        SECONDS["losses"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        optimiser.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
        SECONDS["backward + clip"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        optimiser.step()
        SECONDS["AdamW step"] += time.perf_counter() - t0
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--config", type=Path, default=Path("configs/town.yaml"))
    parser.add_argument("--steps", type=int, default=30, help="training steps to time, after 3 untimed")
    parser.add_argument(
        "--init",
        metavar="CHECKPOINT",
        help="start from these weights, as a fine-tune does (a trained policy samples far fewer distinct "
        "paths than fresh weights: the decoder's share shrinks)",
    )
    parser.add_argument(
        "--pyg-collation",
        action="store_true",
        help="graphs one by one out of the packed split and PyG's DataLoader (how training batched before)",
    )
    args = parser.parse_args()
    torch.set_num_threads(2)
    cfg = load_train_config(args.config)
    torch.manual_seed(cfg.seed)
    nusc = open_nuscenes(cfg.dataroot, cfg.version)
    data = load_split(nusc, cfg.train_split)
    if args.pyg_collation:
        loader = DataLoader(
            data, batch_size=cfg.batch_size, shuffle=True, generator=torch.Generator().manual_seed(0)
        )
    else:
        samples = PackedTrainingSet([PackedSource(data)])
        loader = samples.loader(cfg.batch_size, shuffle=True, generator=torch.Generator().manual_seed(0))
    total = timed_steps(cfg, loader, args.init, args.steps)
    print(
        f"{args.config}, {args.init or 'fresh weights'}: {args.steps} steps of batch {cfg.batch_size}, "
        f"{args.steps * cfg.batch_size / total:.0f} samples/s"
    )
    nested = {
        "policy option table",
        "traversal sampling",
        "de-duplication",
        "k-means into modes",
        "encoders + attention + policy",
        "decoder (path attention, MLP)",
    }
    forward = total - sum(v for k, v in SECONDS.items() if k not in nested)
    rows = [(k, v) for k, v in SECONDS.items()]
    rows.append(("forward, the rest (glue, z, outputs)", forward - sum(SECONDS[k] for k in nested)))
    print(f"{'part':<46} {'ms/step':>8} {'share':>6}")
    for name, seconds in sorted(rows, key=lambda r: -r[1]):
        print(f"{name:<46} {1000 * seconds / args.steps:8.1f} {seconds / total:6.1%}")
    print(f"{'whole step':<46} {1000 * total / args.steps:8.1f}")


if __name__ == "__main__":
    main()
