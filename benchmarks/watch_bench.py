"""How fast `xhgp cf run --watch` answers a save, on the demo town.

    python benchmarks/watch_bench.py [--saves 5]

For a file without world edits (scenarios/examples/identity_edits.yaml) and one with a world edit that is
re-simulated (scenarios/paper/stopped_vehicle_ahead.yaml): the first run (start-up of the warm state
excluded: model, dataset, maps), then each simulated save's re-run (compile, predict, re-simulate, score,
write the report and the figure), as `runner.watch.watch` does it; and, for the re-simulated file, the
re-simulation of its one variant alone on the warm worker.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from contextlib import redirect_stdout
from io import StringIO
from pathlib import Path

from runner.run import Runner
from runner.run_files import run_files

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
            again = []
            for _ in range(args.saves):
                t0 = time.perf_counter()
                with redirect_stdout(StringIO()):
                    run_files([path], Path(tmp), runner=runner)
                again.append(time.perf_counter() - t0)
            again.sort()
            print(
                f"{path.name}: first run {first:.2f} s; a save re-runs in {again[len(again) // 2]:.2f} s "
                f"(median of {args.saves}, fastest {again[0]:.2f}, slowest {again[-1]:.2f}), figures included"
            )
        compiled = [c for c in runner.compile(FILES[1])[1]]
        t0 = time.perf_counter()
        for _ in range(args.saves):
            runner._ground_truths(compiled)
        print(
            f"re-simulating its variant on the warm worker: {(time.perf_counter() - t0) / args.saves:.2f} s"
        )
    runner.close()


if __name__ == "__main__":
    main()
