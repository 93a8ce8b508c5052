"""`xhgp cf check` of a 1,992-variant grid (issue 41's goal: a 2,000-variant valid grid under 10 s) beside
`cf check` of the one file it is made from, alternated in fresh processes.

    python benchmarks/check_grid_bench.py [--repeats 3] [--tree PATH]

The grid is scenarios/paper/bicycle_crosses_focal_path.yaml with its bicycle's crossing time swept over
0.5-6 s (12 values) and an unused counter over 0-165 (166 values): every variant compiles its edits, checks
its plausibility and its expectations. `--tree PATH` runs another checkout's code (a `git worktree` of an
older commit) for a before / after comparison in the same run. Prints the median wall time of each and the
grid's time per variant.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "scenarios" / "paper" / "bicycle_crosses_focal_path.yaml"
VARIANTS = 12 * 166


def grid_file(directory: Path) -> Path:
    """The grid scenario, written into `directory` (its scene is the demo town's, as in the paper file)."""
    text = SOURCE.read_text()
    text = text.replace(
        "cross_path_of: {agent: focal, at: 2.5 s, method: retime}",
        "cross_path_of: {agent: focal, at: '${t}', method: retime}",
    )
    text = text.replace(
        "model_seed: 0\n",
        "model_seed: 0\nsweep:\n  t: {range: {start: 0.5, stop: 6.0, step: 0.5}}\n"
        "  k: {range: {start: 0, stop: 165, step: 1}}\n",
        1,
    )
    path = directory / "grid.yaml"
    path.write_text(text)
    return path


def seconds(tree: Path, file: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    start = time.perf_counter()
    proc = subprocess.run(  # started in / so that `-m` finds `tree`'s xhgp, not the current folder's
        [sys.executable, "-m", "xhgp.cli", "cf", "check", str(file)],
        env=env,
        capture_output=True,
        text=True,
        cwd="/",
    )
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"cf check {file} failed:\n{proc.stderr}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tree", type=Path, help="another checkout to time beside this one")
    args = parser.parse_args()
    trees = {"this checkout": ROOT} | ({f"tree {args.tree}": args.tree.resolve()} if args.tree else {})
    with tempfile.TemporaryDirectory() as tmp:
        grid = grid_file(Path(tmp))
        times: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.repeats):
            for label, tree in trees.items():
                for what, file in (("one file", SOURCE), ("grid", grid)):
                    times.setdefault((label, what), []).append(seconds(tree, file))
    for label in trees:
        one = statistics.median(times[(label, "one file")])
        grid_s = statistics.median(times[(label, "grid")])
        print(
            f"{label}: cf check of the file {one:.2f} s, of the {VARIANTS}-variant grid {grid_s:.2f} s "
            f"({(grid_s - one) / VARIANTS * 1000:.1f} ms a variant; grid / file {grid_s / one:.1f}x)"
        )


if __name__ == "__main__":
    main()
