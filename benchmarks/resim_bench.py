"""Benchmark re-simulation (`xhgp.resim.resimulate`) on a town dataroot (the demo by default).

    python benchmarks/resim_bench.py [--dataroot D] [--split mini_val] [--batches 1,8,32,128]

- the baseline in the same run: the SUMO binary simulating the recording from its start to the last queried
  step with FCD output, as `xhgp synth` does;
- the libsumo replay of the same span with the worker's recorder (what one batch pays once);
- seconds per re-simulated sample for batches of N samples of the split (spawn of the worker, one replay,
  one fork per sample), the edits being none (the identity check) or a stopped car 15 m ahead;
- the identity error (largest distance of a focal future from its annotation) over the largest batch.

The worker is a spawned process, which imports the caller's main module again: keep heavy imports of a
script that uses `Resimulator` inside its functions, as this one does (the `xhgp` command is light).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from xhgp.resim.resimulate import ResimQuery, Resimulator, identity_errors, near_of, sample_step
from xhgp.resim.worker import _Recorder, completed_step
from xhgp.resim.world_edits import InsertVehicle
from xhgp.synth.resim_bundle import open_bundle
from xhgp.synth.simulate import STEP_S
from xhgp.synth.sumo_tools import sumo_binary


def binary_run(bundle, end_step: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        fcd = Path(tmp) / "fcd.xml"
        t0 = time.perf_counter()
        subprocess.run(
            [
                sumo_binary("sumo"),
                *bundle.options(),
                "--end",
                str((end_step + 1) * STEP_S),
                "--fcd-output",
                str(fcd),
            ],
            check=True,
            capture_output=True,
        )
        return time.perf_counter() - t0


def replay(bundle, end_step: int) -> float:
    os.environ.setdefault("LIBSUMO_AS_TRACI", "quiet")
    import libsumo

    t0 = time.perf_counter()
    libsumo.start(["sumo", *bundle.options()])
    recorder = _Recorder(libsumo)
    while completed_step(libsumo) < end_step:
        libsumo.simulationStep()
        recorder.collect(completed_step(libsumo))
    libsumo.close()
    return time.perf_counter() - t0


def stopped_ahead(scene, key: str) -> tuple:
    a, b = scene.to_global(np.array([[0.0, 0.0], [0.0, 15.0]]))
    yaw = float(np.arctan2(b[1] - a[1], b[0] - a[0]))
    return (InsertVehicle(f"bench-{key}", "car", (float(b[0]), float(b[1])), yaw, 0.0, True),)


def main() -> None:
    from xhgp.data.provider import SceneProvider  # here, not above: the spawned worker re-imports this module

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dataroot", default=None)
    parser.add_argument("--version", default=None)
    parser.add_argument("--split", default="mini_val")
    parser.add_argument("--batches", default="1,8,32,128")
    args = parser.parse_args()
    dataset = SceneProvider(args.dataroot, args.version).dataset(None, None)
    bundle = open_bundle(dataset.nusc.dataroot)
    tokens = dataset.splits[args.split]
    sizes = [int(x) for x in args.batches.split(",")]
    picked = tokens[:: max(len(tokens) // max(sizes), 1)][: max(sizes)]
    scenes = {t: dataset.scene(t) for t in picked}
    steps = {t: sample_step(dataset.nusc, s.sample_token) for t, s in scenes.items()}
    last = max(steps.values()) + 12
    print(
        f"{dataset.nusc.dataroot}, split {args.split}: samples at steps {min(steps.values())}..{max(steps.values())}"
    )
    base = binary_run(bundle, last)
    rep = replay(bundle, last)
    print(f"| SUMO binary, recording to step {last} (baseline) | {base:.2f} s | 1.00 |")
    print(f"| libsumo replay with the recorder | {rep:.2f} s | {rep / base:.2f} |")
    print("\n| samples per batch | edits | seconds | s per sample |\n|---|---|---|---|")
    for n in sizes:
        chosen = picked[:: max(len(picked) // n, 1)][:n]
        for label in ("none", "stopped car 15 m ahead"):
            queries = [
                ResimQuery(
                    t,
                    steps[t],
                    stopped_ahead(scenes[t], str(i)) if label != "none" else (),
                    near_of(scenes[t]),
                )
                for i, t in enumerate(chosen)
            ]
            t0 = time.perf_counter()
            with Resimulator(bundle) as resim:
                answers = resim.run(queries)
            seconds = time.perf_counter() - t0
            refused = sum(a.refused is not None for a in answers)
            note = f" ({refused} refused)" if refused else ""
            print(f"| {len(chosen)} | {label}{note} | {seconds:.2f} | {seconds / len(chosen):.3f} |")
    errors = identity_errors(dataset, bundle, picked)
    print(f"\nidentity over {len(errors)} samples: max {max(e.max_m for e in errors) * 1000:.2f} mm")


if __name__ == "__main__":
    main()
