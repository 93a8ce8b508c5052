"""What row-exact products cost: `xhgp.model.rowwise.linear` (blocks of BLOCK_ROWS rows, one MKL thread)
against `F.linear`, alone and inside the model's forward, measured in the same run (ratios; the machines are
shared and noisy, so the two are interleaved and the median of the repeats is taken).

    python benchmarks/rowwise_bench.py [--repeats 7]

- per product shape of a batch-32 forward (the shipped checkpoint, 1000 traversals per agent): ms of each;
- the whole batch-32 forward with row-exact products against the same forward with `F.linear` products
  (every `linear` call patched to exact=False);
- whether the two forwards' modes agree to 1e-4 m (the products round differently, nothing else differs).
"""

from __future__ import annotations

import argparse
import functools
import statistics
import time
from collections.abc import Callable

import torch
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from torch_geometric.loader import DataLoader

import xhgp.model.decoder
import xhgp.model.encoders
import xhgp.model.rowwise
from xhgp.data.dataset import open_nuscenes
from xhgp.data.nuscenes import SceneExtractor
from xhgp.graph import build_heterograph
from xhgp.inference.predict import forward_pass
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint

MODULES = (xhgp.model.rowwise, xhgp.model.encoders, xhgp.model.decoder)
EXACT = xhgp.model.rowwise.linear


def plain(x, weight, bias=None, *, exact=True):
    return EXACT(x, weight, bias, exact=False)


def use(fn: Callable) -> None:
    for module in MODULES:
        module.linear = fn


def median_ms(fn: Callable, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(2)
    nusc = open_nuscenes()
    extractor = SceneExtractor(nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=nusc.dataroot)[::20][:32]
    batch = next(iter(DataLoader([build_heterograph(extractor.scene(t)) for t in tokens], batch_size=32)))
    model, _ = load_checkpoint(SHIPPED_CHECKPOINT)

    shapes: list[tuple] = []

    def recording(x, weight, bias=None, *, exact=True):
        shapes.append((x.detach().clone(), weight.detach().clone(), None if bias is None else bias.detach()))
        return EXACT(x, weight, bias, exact=exact)

    def forward():
        return forward_pass(model, batch, [0] * len(batch.token), batch.token, 1000)

    use(recording)
    forward()
    use(EXACT)
    print(f"products of one batch-32 forward: {len(shapes)}")
    print("   rows  in -> out   F.linear ms   exact ms   ratio")
    biggest = sorted(shapes, key=lambda s: -s[0].numel() * s[1].shape[0])[:6]
    for x, w, b in biggest:
        fast = median_ms(functools.partial(EXACT, x, w, b, exact=False), args.repeats)
        exact = median_ms(functools.partial(EXACT, x, w, b), args.repeats)
        rows = x.numel() // x.shape[-1]
        print(
            f"{rows:7d} {w.shape[1]:3d} -> {w.shape[0]:3d}   {fast:10.2f} {exact:10.2f}   {exact / fast:5.2f}x"
        )

    exact_times, plain_times = [], []
    forward()
    for _ in range(args.repeats):
        use(EXACT)
        exact_times.append(median_ms(forward, 1))
        use(plain)
        plain_times.append(median_ms(forward, 1))
    use(EXACT)
    exact_ms, plain_ms = statistics.median(exact_times), statistics.median(plain_times)
    print(
        f"batch-32 forward, 2 threads: row-exact {exact_ms:.0f} ms, F.linear {plain_ms:.0f} ms, "
        f"ratio {exact_ms / plain_ms:.2f}x (median of {args.repeats}, interleaved)"
    )
    modes_exact = forward().modes
    use(plain)
    modes_plain = forward().modes
    use(EXACT)
    gap = (modes_exact - modes_plain).abs().max().item()
    print(f"largest mode difference between the two: {gap:.2e} m")


if __name__ == "__main__":
    main()
