"""Start-up of the command line (issue 21, section 1): wall time and peak memory of short commands.

    python benchmarks/startup_bench.py [--repeats 5] [--tree PATH]

Each command runs in a fresh process, `--repeats` times; the median wall time and the largest peak RSS are
printed. `--tree PATH` runs another checkout's code (an older commit in a `git worktree`) with this
environment, for a before / after comparison in the same run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = (
    ("xhgp --help", ["--help"]),
    ("xhgp cf check scenarios/paper/stopped_vehicle_ahead.yaml", ["cf", "check", "scenarios/paper/stopped_vehicle_ahead.yaml"]),
)  # fmt: skip


def _run(argv: list[str], tree: Path) -> tuple[float, float]:
    """(wall seconds, peak RSS MB) of `python -m xhgp.cli ARGV` with `tree` first on the path."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "xhgp.cli", *argv], cwd=tree, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    _, status, usage = os.wait4(proc.pid, 0)  # this child's own peak memory
    wall = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    if code:
        raise SystemExit(f"{argv} exited {code}")
    return wall, usage.ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--tree", type=Path, default=ROOT)
    args = parser.parse_args()
    tree = args.tree.resolve()
    print(f"code: {tree}")
    print("| command | median wall (s) | min | max | peak RSS (MB) |")
    print("|---|---|---|---|---|")
    for label, argv in COMMANDS:
        _run(argv, tree)  # warm the file cache
        runs = [_run(argv, tree) for _ in range(args.repeats)]
        walls = [w for w, _ in runs]
        print(f"| `{label}` | {statistics.median(walls):.2f} | {min(walls):.2f} | {max(walls):.2f} | "
              f"{max(m for _, m in runs):.0f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
