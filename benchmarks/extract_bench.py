"""Benchmark Scene extraction: samples/s per core, growth with dataset size, memory, cache size, load time.

    python benchmarks/extract_bench.py [--samples 400] [--big-scenes 160]

Runs on the demo town and on a bigger town generated here (`--big-scenes` scenes), so the per-sample cost
can be compared across dataset sizes. The baseline, measured in the same run on the same tokens, does what
the reference implementation does per sample: the devkit's `get_records_in_radius` (a scan of every lane
record), `discretize_lanes` of the hits, and pairwise Python loops for proximal edges.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    from pathlib import Path
    from nuscenes import NuScenes
    from xhgp.packed_graphs import extract_and_pack, load_split
    root, version, split, limit, workers, out = json.loads(sys.argv[1])
    nusc = NuScenes(version, root, verbose=False)
    t0 = time.perf_counter()
    r = extract_and_pack(nusc, split, Path(out), workers=workers, progress=False, limit=limit)
    seconds = time.perf_counter() - t0
    entries = sum(p.stat().st_size for p in (r.directory / "entries").glob("*.json.gz"))
    packed = (r.directory / "packed.pt").stat().st_size
    t1 = time.perf_counter()
    ds = load_split(nusc, split, Path(out), limit=limit)
    graphs = [ds[i] for i in range(len(ds))]
    load_s = time.perf_counter() - t1
    rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rss_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(json.dumps({"n": r.tokens, "seconds": seconds, "entries_bytes": entries, "packed_bytes": packed,
                      "load_s": load_s, "rss_mb": max(rss_self, rss_children)}))
    """
)


def naive_lanes(nusc_map, helper, token: str) -> int:
    """The reference's per-sample lane work: radius query over all records, discretise, O(N^2) proximal."""
    import numpy as np

    instance, sample = token.split("_")
    x, y = helper.get_sample_annotation(instance, sample)["translation"][:2]
    records = nusc_map.get_records_in_radius(x, y, 80.0, ["lane", "lane_connector"])
    tokens = records["lane"] + records["lane_connector"]
    lanes = nusc_map.discretize_lanes(tokens, 1.0)
    nodes = []
    for t in tokens:
        poses = np.asarray(lanes[t])
        for piece in np.array_split(poses, max(1, math.ceil(len(poses) / 20))):
            nodes.append(piece)
    edges = 0
    for i in range(len(nodes)):
        for j in range(len(nodes)):
            if i == j:
                continue
            d = min(math.hypot(p[0] - q[0], p[1] - q[1]) for p in nodes[i] for q in nodes[j])
            if d <= 4.0:
                edges += 1
    return edges


def run_extract(root: str, version: str, split: str, limit: int, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        arg = json.dumps([root, version, split, limit, workers, tmp])
        out = subprocess.run([sys.executable, "-c", CHILD, arg], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=400, help="tokens per measurement")
    parser.add_argument("--big-scenes", type=int, default=160, help="scenes of the bigger generated town")
    parser.add_argument("--baseline-samples", type=int, default=15)
    args = parser.parse_args()

    from nuscenes import NuScenes
    from nuscenes.eval.prediction.splits import get_prediction_challenge_split
    from nuscenes.map_expansion.map_api import NuScenesMap
    from nuscenes.prediction import PredictHelper

    from xhgp.data.demo import demo_dataroot
    from xhgp.data.nuscenes import SceneExtractor
    from xhgp.synth.pipeline import SynthSettings, synthesize

    demo = str(demo_dataroot())
    with tempfile.TemporaryDirectory() as tmp:
        big = Path(tmp) / "big"
        synthesize(big, SynthSettings(seed=1, scenes={"train": args.big_scenes}), progress=False)
        rows = []
        for label, root, version, split in (
            ("demo (10 scenes)", demo, "v1.0-mini", "mini_train"),
            (f"town ({args.big_scenes} scenes)", str(big), "v1.0-trainval", "train"),
        ):
            for workers in (1, 2):
                r = run_extract(root, version, split, args.samples, workers)
                rows.append((label, workers, r))

        print("## Extraction (`xhgp extract`), fresh process per row\n")
        print(
            "| dataset | workers | samples | samples/s | samples/s per core | entry .json.gz B/sample | packed B/sample | load all (s) | max RSS MB |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        for label, workers, r in rows:
            rate = r["n"] / r["seconds"]
            print(
                f"| {label} | {workers} | {r['n']} | {rate:.1f} | {rate / workers:.1f} | {r['entries_bytes'] / r['n']:.0f} | "
                f"{r['packed_bytes'] / r['n']:.0f} | {r['load_s']:.2f} | {r['rss_mb']:.0f} |"
            )

        nusc = NuScenes("v1.0-trainval", str(big), verbose=False)
        helper = PredictHelper(nusc)
        nusc_map = NuScenesMap(str(big), "singapore-onenorth")
        tokens = get_prediction_challenge_split("train", dataroot=str(big))[: args.baseline_samples]
        t0 = time.perf_counter()
        for t in tokens:
            naive_lanes(nusc_map, helper, t)
        naive = (time.perf_counter() - t0) / len(tokens)
        extractor = SceneExtractor(nusc)
        extractor.scene(tokens[0])  # build the map index outside the timing (once per map and process)
        t0 = time.perf_counter()
        for t in tokens:
            extractor.scene(t)
        ours = (time.perf_counter() - t0) / len(tokens)
        print(f"\n## Per-sample cost against the reference's approach ({len(tokens)} samples, 1 core)\n")
        print("| method | ms/sample |")
        print("|---|---|")
        print(f"| reference-style: radius scan + O(N^2) proximal loops (lanes only) | {naive * 1000:.0f} |")
        print(f"| SceneExtractor (whole Scene: agents, lanes, edges, traversal) | {ours * 1000:.1f} |")
        print(f"| ratio | {naive / ours:.0f}x |")
    print(f"\nbenchmark process max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
