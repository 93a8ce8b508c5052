"""Two torch jobs on the same cores (issue 21, section 3): one study alone against two side by side.

    python benchmarks/contention_bench.py [--study scenarios/studies/recall-demo.yaml] [--repeats 1]

Each job is `xhgp cf study STUDY --out <fresh folder>` in its own process (nothing reused between runs).
For each OpenMP waiting setting - the default (libgomp spins about 300,000 times before it sleeps),
OMP_WAIT_POLICY=PASSIVE (sleeps at once), and GOMP_SPINCOUNT=N (libgomp's own bound on the spinning: `--spins`)
- and torch thread count (the default: every core; 1), it times one job alone and two started together, and
prints the wall time of the pair over the one alone: 2.0 is fair sharing of the cores, more is the collapse
the issue measured.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
XHGP = Path(sys.executable).with_name("xhgp")


def _jobs(study: str, count: int, env: dict, tmp: Path) -> float:
    """Wall seconds until `count` studies started together have all finished."""
    start = time.perf_counter()
    procs = []
    for i in range(count):
        out = Path(tempfile.mkdtemp(dir=tmp))
        procs.append(
            subprocess.Popen(
                [str(XHGP), "cf", "study", study, "--out", str(out / f"job{i}"), "--quiet", "--no-figures"],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )
        )
    for p in procs:
        _, err = p.communicate()
        if p.returncode:
            raise SystemExit(f"a study failed: {err.decode()[-2000:]}")
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--study", default=str(ROOT / "scenarios" / "studies" / "recall-demo.yaml"))
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument(
        "--spins", type=int, nargs="*", default=[1000, 30000], help="GOMP_SPINCOUNT values to try"
    )
    parser.add_argument(
        "--threads", nargs="*", default=["", "1"], help="XHGP_THREADS values ('' = all cores)"
    )
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores; study {args.study}")
    print("| waiting | torch threads | one alone (s) | two together (s) | ratio |")
    print("|---|---|---|---|---|")
    waiting = [{}, {"OMP_WAIT_POLICY": "PASSIVE"}, *({"GOMP_SPINCOUNT": str(n)} for n in args.spins)]
    ours = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "XHGP_THREADS")
    with tempfile.TemporaryDirectory() as tmp:
        for wait in waiting:
            for threads in args.threads:
                env = {k: v for k, v in os.environ.items() if k not in ours} | wait
                policy = " ".join(f"{k}={v}" for k, v in wait.items())
                if threads:
                    env["XHGP_THREADS"] = threads
                alone = min(_jobs(args.study, 1, env, Path(tmp)) for _ in range(args.repeats))
                pair = min(_jobs(args.study, 2, env, Path(tmp)) for _ in range(args.repeats))
                print(
                    f"| {policy or 'default'} | {threads or 'all cores'} | {alone:.1f} | {pair:.1f} | "
                    f"{pair / alone:.2f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
