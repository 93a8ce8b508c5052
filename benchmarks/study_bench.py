"""Benchmark studies (`xhgp cf study`): model evaluations per second with 1 and 2 local workers and with Ray,
on the demo town with the shipped checkpoint, and the peak memory of each run.

    python benchmarks/study_bench.py [--samples 60]

A model evaluation is one prediction of a (sample, variant) pair or of a sample's factual scene, with its
compilation, scoring and storage. Each row runs the study in a fresh process and a fresh store, so start-up
(loading the devkit tables, the model, the workers) is included; the rate counts evaluations over the
study's wall time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STUDY = """version: 1
name: bench
samples: {{split: mini_train, every: {every}, limit: {samples}}}
bootstrap: {{resamples: 200}}
most_affected: 0
scenarios:
  - name: lanes
    scenario:
      seed: 11
      checks: {{focal_without_lane: ignore}}
      sweep: {{recall: [1.0, 0.95, 0.9, 0.8, 0.5, 0.2, 0.0]}}
      edits: [{{op: lane_recall, recall: "${{recall}}"}}]
  - name: agents
    scenario:
      seed: 11
      sweep: {{recall: [1.0, 0.95, 0.9, 0.8, 0.5, 0.2, 0.0]}}
      edits: [{{op: agent_recall, recall: "${{recall}}"}}]
"""

CHILD = """
import json, resource, sys, time
from runner.studies.study import run_study
t0 = time.perf_counter()
r = run_study(sys.argv[1], sys.argv[2], workers=int(sys.argv[3]), executor=sys.argv[4], progress=False)
wall = time.perf_counter() - t0
own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
print(json.dumps({"rows": len(r.rows), "wall": wall, "rss_driver": own, "rss_child": kids}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=60)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "bench.yaml"
        study.write_text(STUDY.format(samples=args.samples, every=max(1, 1800 // args.samples)))
        for executor, workers in (("local", 1), ("local", 2), ("ray", 2)):
            out = Path(tmp) / f"{executor}-{workers}"
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-c", CHILD, str(study), str(out), str(workers), executor],
                capture_output=True,
                text=True,
            )
            if proc.returncode != 0:
                print(f"{executor} x{workers}: failed: {proc.stderr[-400:]}")
                continue
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            print(
                f"{executor:5s} x{workers}: {r['rows']} evaluations in {r['wall']:.1f} s "
                f"({r['rows'] / r['wall']:.0f} /s; process {time.perf_counter() - t0:.1f} s), "
                f"max RSS driver {r['rss_driver']:.0f} MB, largest worker {r['rss_child']:.0f} MB"
            )


if __name__ == "__main__":
    main()
