"""Training throughput of the library's own training loop, this checkout against another, alternated:

    python benchmarks/train_speed_bench.py --tree PATH [--rounds 3] [--steps 24] [--config configs/town.yaml]

Each run is a fresh process that builds the config's loader (`xhgp.training.train._loader`: packed split,
shuffling, batching) and its model, optimiser and generator (`_start_or_resume`), then times
`_train_epoch` over the first `--steps` batches of the epoch after `--warmup` untimed ones: loading,
flips and augmentation, forward, losses, backward, clipping and AdamW, as `xhgp train` runs them. Two
settings: fresh weights (a run's first epoch) and the weights of `--init` (a fine-tune, whose policy
samples far fewer distinct paths). `--tree PATH` is another checkout (a `git worktree` of an older
commit), run with the same interpreter; rounds alternate the two so a busy host slows both alike.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CHILD = r"""
import itertools, json, os, sys, time
sys.path = [p for p in sys.path if p not in ("", os.getcwd())]  # the tree's xhgp (PYTHONPATH), not cwd's
from dataclasses import replace
import torch
from xhgp.data.dataset import open_nuscenes
from xhgp.training import train as training
from xhgp.training.config import load_train_config
config, init, steps, warmup, samples = sys.argv[1], sys.argv[2] or None, *map(int, sys.argv[3:6])
torch.set_num_threads(int(os.environ.get("BENCH_THREADS", "2")))
cfg = load_train_config(config)
cfg = replace(cfg, init_checkpoint=init, model=replace(cfg.model, samples_train=samples))
nusc = open_nuscenes(cfg.dataroot, cfg.version)
ranks = training.Ranks()
loader = training._loader(nusc, cfg.train_split, cfg.limit_train, cfg, True, False, ranks)
start = training._initial_weights(cfg) if init else None
state = training._start_or_resume(cfg, training.Path("/nonexistent/last.pt"), ranks, False, start)

class First:
    def __init__(self, n): self.n = n
    def __iter__(self): return itertools.islice(iter(loader), self.n)
    def __len__(self): return self.n

training._train_epoch(cfg, state.model, state, First(warmup), 0, "cpu", False)
t0 = time.perf_counter()
training._train_epoch(cfg, state.model, state, First(steps), 0, "cpu", False)
import xhgp
print(json.dumps({"code": xhgp.__file__, "samples_per_s": steps * cfg.batch_size / (time.perf_counter() - t0)}))
"""


def run(tree: Path, args: argparse.Namespace, init: str) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            CHILD,
            str(args.config.resolve()),
            init,
            str(args.steps),
            str(args.warmup),
            str(args.samples),
        ],
        env=env,
        cwd=Path.cwd(),  # the config's relative dataroot
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: {proc.stderr[-2000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    if not Path(result["code"]).resolve().is_relative_to(tree):
        raise SystemExit(f"{tree}: the child ran the code of {result['code']}")
    return result["samples_per_s"]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--tree", type=Path, required=True, help="the other checkout (the baseline)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=24, help="timed batches per run")
    parser.add_argument("--warmup", type=int, default=3, help="untimed batches before them")
    parser.add_argument("--samples", type=int, default=100, help="traversals sampled per agent")
    parser.add_argument("--config", type=Path, default=Path("configs/town.yaml"))
    parser.add_argument("--init", default="xhgp-town", help="the fine-tune setting's starting weights")
    args = parser.parse_args()
    here = Path(__file__).resolve().parent.parent
    start = time.perf_counter()
    for setting, init in (("fresh weights", ""), (f"from {args.init}", args.init)):
        figures: dict[str, list[float]] = {"baseline": [], "this checkout": []}
        for _ in range(args.rounds):
            figures["baseline"].append(run(args.tree.resolve(), args, init))
            figures["this checkout"].append(run(here, args, init))
        base, ours = (statistics.median(v) for v in figures.values())
        print(
            f"{setting}, batch 32, {args.samples} traversals, samples/s: baseline "
            f"{', '.join(f'{v:.0f}' for v in figures['baseline'])} | this checkout "
            f"{', '.join(f'{v:.0f}' for v in figures['this checkout'])} | ratio per round "
            f"{', '.join(f'{o / b:.2f}' for b, o in zip(*figures.values(), strict=True))}, of the medians "
            f"{ours / base:.2f}x"
        )
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
