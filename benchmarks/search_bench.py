"""`xhgp cf search` against its baselines, on the shipped search examples (demo town):

    python benchmarks/search_bench.py [--budget 24] [--seeds 3]

- find: for each example and sampler (TPE, random, grid), over `--seeds` seeds at the same budget,
  whether a failing variant was found, the evaluations before the first failure, and the smallest margin;
- boundary: the evaluations bisection needs to reach the tolerance, against the points of a grid at
  that tolerance over the whole range;
- speed: evaluations per second of a search against `xhgp cf run` of the same variants as one sweep
  file (the search's own batch files run again), in this process.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from runner.search.run_search import SearchRequest, search_file
from runner.single.run import Runner

EXAMPLES = Path(__file__).resolve().parents[1] / "scenarios" / "search"
FIND = ("stopped-car-distance", "bicycle-crossing", "lane-recall")
BOUNDARIES = (("stopped-car-distance", "distance", 1.0, 52.0), ("lane-recall", "recall", 0.05, 1.0))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--budget", type=int, default=24)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="search-bench-"))
    print(f"find, budget {args.budget}, seeds 0..{args.seeds - 1}:")
    print(
        "| example | sampler | runs with a failure | evaluations to the first (per run) | smallest margin (per run) | s |"
    )
    print("|---|---|---|---|---|---|")
    timing = None
    for name in FIND:
        for sampler in ("tpe", "random", "grid"):
            seeds = range(1 if sampler == "grid" else args.seeds)
            found, first, smallest = 0, [], []
            t0 = time.perf_counter()
            for seed in seeds:
                out = tmp / f"{name}-{sampler}-{seed}"
                request = SearchRequest(budget=args.budget, sampler=sampler, seed=seed)
                done = search_file(EXAMPLES / f"{name}.yaml", out, request=request, progress=False)
                evaluations = done.outcomes[0].evaluations
                failing = [i for i, e in enumerate(evaluations) if e.failed]
                found += bool(failing)
                first.append(str(failing[0] + 1) if failing else "-")
                margins = [e.margin for e in evaluations if e.margin is not None]
                smallest.append(f"{min(margins):.3g}" if margins else "-")
                if timing is None:
                    timing = (out, time.perf_counter() - t0, len(evaluations))
            seconds = time.perf_counter() - t0
            print(
                f"| {name} | {sampler} | {found} of {len(seeds)} | {', '.join(first)} | {', '.join(smallest)} "
                f"| {seconds:.0f} |"
            )
    print("\nboundary:")
    for name, axis, tolerance, span in BOUNDARIES:
        request = SearchRequest(boundary_axis=axis, tolerance=tolerance)
        done = search_file(
            EXAMPLES / f"{name}.yaml", tmp / f"{name}-boundary", request=request, progress=False
        )
        o = done.outcomes[0]
        grid = int(span / tolerance) + 1
        where = f"[{o.boundary[0]:.4g}, {o.boundary[1]:.4g}]" if o.boundary else "no flip"
        print(
            f"  {name} along {axis}: {where} in {len(o.evaluations)} evaluations (a {tolerance:g} grid: {grid})"
        )
    out, seconds, count = timing
    runner = Runner.from_specs([], keep_going=True)
    t0 = time.perf_counter()
    ran = sum(len(runner.run(path).variants) for path in sorted((out / "trials").glob("*.yaml")))
    again = time.perf_counter() - t0
    runner.close()
    print(
        f"\nspeed: the first search {count / seconds:.2f} evaluations/s, cf run of its {ran} variants "
        f"{ran / again:.2f} variants/s, ratio {(count / seconds) / (ran / again):.2f}"
    )


if __name__ == "__main__":
    main()
