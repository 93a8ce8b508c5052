"""What a second predictor costs in `xhgp cf run` (docs/predictors.md), on the demo town.

    python benchmarks/predictors_bench.py [--variants 13] [--repeats 5]

On the runner benchmark's 13-variant lane-recall sweep (benchmarks/runner_bench.py), default noise floor
(3 seeds), after start-up:
- variant evaluations per second with one predictor (the shipped checkpoint), and with a second one beside
  it (the second shipped checkpoint; the devkit's physics oracle);
- each second predictor alone on the same 17 inputs (the factual sample, its 3 noise seeds, 13 variants):
  its own inference cost, the baseline its extra cost in the runner is compared with.
The file is compiled once for all predictors: the extra time of a second predictor should be its
inference plus scoring and diffing its predictions, no compiling.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from runner_bench import sweep_file  # benchmarks/runner_bench.py
from timing import timed  # benchmarks/timing.py

from runner.single.run import Runner
from xhgp.inference import InferenceInput
from xhgp.inference.predictor_spec import load_predictor

SECOND = ("xhgp-town-counterfactual", "physics:oracle")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--variants", type=int, default=13)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    first = load_predictor("xhgp-town")
    with tempfile.TemporaryDirectory() as tmp:
        path = sweep_file(Path(tmp), args.variants)
        one = Runner((first,))
        base = timed(lambda: one.run_all(path), args.repeats, warmup=True)
        print(
            f"1 predictor (xhgp-town): {base:.3f} s per file, {args.variants / base:.0f} variant evaluations/s"
        )
        compiled = one.compile(path)[1]
        factual = compiled[0].base
        inputs = [InferenceInput(factual, seed=s) for s in range(4)]
        inputs += [InferenceInput(c.scene, c.graph, factual.token) for c in compiled]
        for spec in SECOND:
            second = load_predictor(spec)
            both = Runner((first, second))
            dt = timed(lambda both=both: both.run_all(path), args.repeats, warmup=True)
            alone = timed(lambda second=second: second.predict(inputs, 0), args.repeats, warmup=True)
            print(
                f"2 predictors (xhgp-town + {second.name}): {dt:.3f} s per file, "
                f"{2 * args.variants / dt:.0f} variant evaluations/s; extra {dt - base:.3f} s against "
                f"{alone:.3f} s for {second.name}'s own {len(inputs)} predictions ({(dt - base) / max(alone, 1e-9):.2f}x)"
            )


if __name__ == "__main__":
    main()
