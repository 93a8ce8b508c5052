"""Benchmark the runner (`xhgp cf run`) on the demo town with the shipped checkpoint.

    python benchmarks/runner_bench.py [--variants 13] [--repeats 3]

- variant evaluations per second for a file of N variants (a lane-recall sweep), after start-up: compile,
  predict the factual sample, the N variants and the noise-floor predictions, diff, score with the devkit
  metrics, evaluate the expectations - everything `Runner.run` does except writing files;
- the same with --noise-seeds 0 (the predictions of the variants only);
- the model alone on the same inputs (`predict_samples`), as the baseline in the same run;
- the end-to-end wall time of the README's main command (`xhgp demo`, a fresh process; the set-up of
  `./tasks.sh` is not included), and its peak memory.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import timed  # benchmarks/timing.py

from runner.single.run import Runner
from xhgp.allocator import keep_freed_memory
from xhgp.inference import InferenceInput, predict_samples

TOKEN = "ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5"


def sweep_file(directory: Path, n: int) -> Path:
    recalls = ", ".join(f"{1 - 0.05 * i:.2f}" for i in range(n))
    path = directory / "sweep.yaml"
    path.write_text(
        f"version: 1\nname: bench\nscene: {{token: {TOKEN}}}\nseed: 1\n"
        f"checks: {{focal_without_lane: ignore}}\nsweep: {{recall: [{recalls}]}}\n"
        "edits:\n  - {op: lane_recall, recall: '${recall}'}\n"
        "expect:\n  - {quantity: route_change, at_most: 100 %}\n"
        "  - {quantity: mean_speed, at: 6 s, of: relative_change, between: [-100 %, 1000 %]}\n"
    )
    return path


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--variants", type=int, default=13)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    keep_freed_memory(os.environ)  # as the command line runs (GLIBC_TUNABLES= keeps glibc's defaults)
    with tempfile.TemporaryDirectory() as tmp:
        path = sweep_file(Path(tmp), args.variants)
        for noise in (3, 0):
            runner = Runner.from_checkpoint(noise_seeds=noise)
            dt = timed(lambda runner=runner: runner.run(path), args.repeats, warmup=True)
            print(
                f"cf run, {args.variants} variants, noise seeds {noise}: {dt:.3f} s per file, "
                f"{args.variants / dt:.0f} variant evaluations/s"
            )
        compiled = runner.compile(path)[1]
        inputs = [InferenceInput(c.base) for c in compiled[:1]] + [
            InferenceInput(c.scene, c.graph, c.base.token) for c in compiled
        ]
        dt = timed(lambda: predict_samples(runner.model, inputs), args.repeats, warmup=True)
        print(
            f"model alone (predict_samples), {len(inputs)} samples: {dt:.3f} s, {len(inputs) / dt:.0f} samples/s"
        )
    print(f"max RSS of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "xhgp.cli", "demo", "--out", tmp], capture_output=True, text=True
        )
        wall = time.perf_counter() - t0
        child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(
            f"xhgp demo (main command, fresh process, 4 paper scenarios): {wall:.1f} s, exit {proc.returncode}, "
            f"max RSS {child:.0f} MB"
        )


if __name__ == "__main__":
    main()
