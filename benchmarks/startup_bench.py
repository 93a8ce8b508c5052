"""Start-up of the command line (issue 21, section 1): wall time and peak memory of short commands.

    python benchmarks/startup_bench.py [--repeats 5] [--tree PATH] [--runs]

Each command runs in a fresh process, `--repeats` times; the median wall time and the largest peak RSS are
printed. `--tree PATH` runs another checkout's code (an older commit in a `git worktree`) with this
environment, for a before / after comparison in the same run. The cache is a private one (the demo's
unpacking shared with `$XHGP_CACHE`): "cold" rows empty the start-up index before every run (the first
start on a dataset), the others keep it (every later start). `--runs` adds `cf run` with and without
re-simulation.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FILE = "scenarios/paper/stopped_vehicle_ahead.yaml"
COMMANDS = (  # (label, argv, empty the start-up index before each run)
    ("xhgp --help", ["--help"], False),
    (f"xhgp cf check {FILE} (cold index)", ["cf", "check", FILE], True),
    (f"xhgp cf check {FILE}", ["cf", "check", FILE], False),
)
RUNS = (
    (f"xhgp cf run {FILE} --no-resim", ["cf", "run", FILE, "--no-resim", "--out", "{out}"], False),
    (f"xhgp cf run {FILE}", ["cf", "run", FILE, "--out", "{out}"], False),
)


def _private_cache() -> Path:
    """A cache directory of its own that shares the user's unpacked demo (no unpacking timed)."""
    from xhgp.data.demo import cache_root, demo_dataroot

    demo_dataroot()
    cache = Path(tempfile.mkdtemp(prefix="xhgp-startup-"))
    (cache / "demo").symlink_to(cache_root() / "demo")
    return cache


def _run(argv: list[str], tree: Path, cache: Path) -> tuple[float, float]:
    """(wall seconds, peak RSS MB) of `python -m xhgp.cli ARGV` with `tree` first on the path."""
    out = tempfile.mkdtemp(prefix="xhgp-startup-out-")
    argv = [a.replace("{out}", out) for a in argv]
    env = {**os.environ, "PYTHONPATH": str(tree), "XHGP_CACHE": str(cache)}
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "xhgp.cli", *argv],
        cwd=tree,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _, status, usage = os.wait4(proc.pid, 0)  # this child's own peak memory
    wall = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    shutil.rmtree(out, ignore_errors=True)
    if code not in ((0, 1) if argv[:2] == ["cf", "run"] else (0,)):  # cf run: 1 = an expectation failed
        raise SystemExit(f"{argv} exited {code}")
    return wall, usage.ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--tree", type=Path, default=ROOT)
    parser.add_argument(
        "--runs", action="store_true", help="also time cf run (with and without re-simulation)"
    )
    args = parser.parse_args()
    tree = args.tree.resolve()
    cache = _private_cache()
    print(f"code: {tree}")
    print("| command | median wall (s) | min | max | peak RSS (MB) |")
    print("|---|---|---|---|---|")
    for label, argv, cold in COMMANDS + (RUNS if args.runs else ()):
        _run(argv, tree, cache)  # warm the file cache (and fill the start-up index)
        runs = []
        for _ in range(args.repeats):
            if cold:
                shutil.rmtree(cache / "index", ignore_errors=True)
            runs.append(_run(argv, tree, cache))
        walls = [w for w, _ in runs]
        print(
            f"| `{label}` | {statistics.median(walls):.2f} | {min(walls):.2f} | {max(walls):.2f} | "
            f"{max(m for _, m in runs):.0f} |",
            flush=True,
        )
    shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
