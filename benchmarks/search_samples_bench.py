"""The samplers of `xhgp cf search` over many samples: on how many (scenario, sample) pairs each finds a
failing variant at equal budget, with the grid at 8x the budget as the reference for how many pairs have a
failure at all.

    python benchmarks/search_samples_bench.py [--samples 12] [--budget 24] [--workers 2]

Each shipped search example (`scenarios/search/`) becomes a study over moving cars of the demo's mini_val
(its edits and expectations kept; the bicycle example's bicycle chosen as the sample's nearest bicycle),
searched by `xhgp cf search STUDY` with TPE (the default), random and grid sampling, seed 0, without
re-simulation (no expectation of these files reads the true future).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import yaml

from runner.search.run_search import SearchRequest
from runner.search.study_search import search_study

EXAMPLES = Path(__file__).resolve().parents[1] / "scenarios" / "search"
NAMES = ("stopped-car-distance", "bicycle-crossing", "lane-recall")
SAMPLERS = (("tpe", 1), ("random", 1), ("grid", 8))  # (sampler, budget multiple)


def study_of(name: str, samples: int, folder: Path) -> Path:
    """The example `name` as a study over `samples` moving cars of the demo's mini_val."""
    doc = yaml.safe_load((EXAMPLES / f"{name}.yaml").read_text())
    scenario = {k: v for k, v in doc.items() if k not in ("version", "name", "description", "scene")}
    for edit in scenario["edits"]:
        if edit.get("agents", {}).get("token"):  # a recorded agent of the example's own sample
            edit["agents"] = {"category": "vehicle.bicycle", "nearest": 1}
    study = {
        "version": 1,
        "name": f"{name}-over-samples",
        "samples": {
            "split": "mini_val",
            "category": "vehicle.car",
            "min_speed": "3 m/s",
            "every": 5,
            "limit": samples,
        },
        "model_seed": 0,
        "scenarios": [{"name": name, "scenario": scenario}],
    }
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(study, sort_keys=False))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=12)
    parser.add_argument("--budget", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="search-samples-bench-"))
    print(f"{args.samples} samples per example, budget {args.budget} (grid {8 * args.budget}), seed 0:")
    print("| example | sampler | budget | pairs with a failure | pairs measured | evaluations | s |")
    print("|---|---|---|---|---|---|---|")
    totals: dict[str, int] = {}
    for name in NAMES:
        study = study_of(name, args.samples, tmp)
        for sampler, multiple in SAMPLERS:
            budget = multiple * args.budget
            request = SearchRequest(budget=budget, sampler=sampler, seed=0)
            t0 = time.perf_counter()
            run = search_study(
                study,
                tmp / f"{name}-{sampler}",
                request=request,
                resimulate=False,
                workers=args.workers,
                progress=False,
            )
            seconds = time.perf_counter() - t0
            found = sum(o.failures > 0 for o in run.outcomes)
            measured = sum(o.smallest_margin is not None for o in run.outcomes)
            evaluations = sum(o.evaluations for o in run.outcomes)
            totals[sampler] = totals.get(sampler, 0) + found
            print(
                f"| {name} | {sampler} | {budget} | {found} of {len(run.outcomes)} | {measured} | {evaluations} | "
                f"{seconds:.0f} |"
            )
    ratio = totals["tpe"] / totals["random"] if totals["random"] else float("inf")
    print(
        f"\nall examples: tpe {totals['tpe']}, random {totals['random']}, grid at 8x {totals['grid']} pairs with a "
        f"failure; tpe / random {ratio:.2f}"
    )


if __name__ == "__main__":
    main()
