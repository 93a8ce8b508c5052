"""How fast `xhgp cf run --watch` answers a save, on the demo town.

    python benchmarks/watch_bench.py [--saves 5]

For a file without world edits (scenarios/examples/identity_edits.yaml) and one with a world edit that is
re-simulated (scenarios/paper/stopped_vehicle_ahead.yaml): the first run (start-up of the warm state
included: model, dataset, maps, the re-simulation worker), then each simulated save's re-run as
`runner.single.watch` does it - the summary and report first (compile, predict, re-simulate, score, write
report.json and report.md), then the figure; and, for the re-simulated file, the re-simulation of its one
variant alone on the warm worker.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

from runner.single.outputs import add_figures
from runner.single.run import Runner
from runner.single.run_files import run_files

ROOT = Path(__file__).resolve().parents[1]
FILES = (
    ROOT / "scenarios" / "examples" / "identity_edits.yaml",
    ROOT / "scenarios" / "paper" / "stopped_vehicle_ahead.yaml",
)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--saves", type=int, default=5)
    args = parser.parse_args()
    runner = Runner.from_checkpoint()
    with tempfile.TemporaryDirectory() as tmp:
        for path in FILES:
            t0 = time.perf_counter()
            with redirect_stdout(StringIO()):
                run_files([path], Path(tmp), runner=runner)
            first = time.perf_counter() - t0
            summary, drawing = [], []
            for _ in range(args.saves):
                written: list = []
                t0 = time.perf_counter()
                with redirect_stdout(StringIO()):
                    run_files([path], Path(tmp), runner=runner, figures=False, written_to=written)
                t1 = time.perf_counter()
                for result, target in written:
                    add_figures(result, target)
                summary.append(t1 - t0)
                drawing.append(time.perf_counter() - t1)
            summary.sort()
            drawing.sort()
            mid = len(summary) // 2
            print(
                f"{path.name}: first run {first:.2f} s; a save shows its summary in {summary[mid]:.2f} s "
                f"(median of {args.saves}, {summary[0]:.2f}-{summary[-1]:.2f}), then its figure in {drawing[mid]:.2f} s"
            )
        compiled = list(runner.compile(FILES[1])[1])
        t0 = time.perf_counter()
        for _ in range(args.saves):
            runner._ground_truths(compiled)
        print(
            f"re-simulating its variant on the warm worker: {(time.perf_counter() - t0) / args.saves:.2f} s"
        )
    runner.close()


if __name__ == "__main__":
    main()
