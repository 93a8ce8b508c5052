"""Benchmark the synthetic town: generation time per scene count, devkit load time, off-road metric memory.

    python benchmarks/synth_bench.py [--scenes 10 40 160]

Every figure comes from this run on this machine; ratios compare against a baseline measured in the same run
(the stock devkit OffRoadRate for the light one). Each measurement runs in a fresh subprocess so that peak
memory (max RSS) is its own.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    kind, arg = sys.argv[1], sys.argv[2]
    t0 = time.perf_counter()
    if kind == "synth":
        from pathlib import Path
        from xhgp.synth.pipeline import SynthSettings, synthesize
        n, out = json.loads(arg)
        summary = synthesize(Path(out), SynthSettings(seed=0, scenes={"train": n}), progress=False)
        extra = {"annotations": summary["annotations"], "tokens": summary["splits"]["train"]["prediction_tokens"]}
    elif kind == "load":
        from nuscenes import NuScenes
        from nuscenes.map_expansion.map_api import NuScenesMap
        from nuscenes.prediction import PredictHelper
        from xhgp.data.demo import demo_dataroot
        root = demo_dataroot()
        t0 = time.perf_counter()
        nusc = NuScenes("v1.0-mini", str(root), verbose=False)
        t1 = time.perf_counter()
        PredictHelper(nusc)
        t2 = time.perf_counter()
        NuScenesMap(str(root), "singapore-onenorth")
        extra = {"nuscenes_s": t1 - t0, "helper_s": t2 - t1, "map_s": time.perf_counter() - t2}
    elif kind in ("offroad_stock", "offroad_light"):
        from nuscenes import NuScenes
        from nuscenes.eval.prediction.metrics import OffRoadRate, RowMean
        from nuscenes.prediction import PredictHelper
        from xhgp.data.demo import demo_dataroot
        from xhgp.metrics.offroad import LightOffRoadRate
        helper = PredictHelper(NuScenes("v1.0-mini", str(demo_dataroot()), verbose=False))
        t0 = time.perf_counter()
        (OffRoadRate if kind == "offroad_stock" else LightOffRoadRate)(helper, [RowMean()])
        extra = {}
    seconds = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"seconds": seconds, "max_rss_mb": rss_mb, **extra}))
    """
)


def measure(kind: str, arg: str = "") -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, kind, arg], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--scenes", type=int, nargs="+", default=[10, 40, 160])
    args = parser.parse_args()

    print("## Generation (xhgp synth, seed 0, all scenes in train)\n")
    print("| scenes | seconds | s/scene | annotations | prediction tokens | max RSS MB |")
    print("|---|---|---|---|---|---|")
    for n in args.scenes:
        with tempfile.TemporaryDirectory() as tmp:
            r = measure("synth", json.dumps([n, str(Path(tmp) / "town")]))
        print(
            f"| {n} | {r['seconds']:.1f} | {r['seconds'] / n:.2f} | {r['annotations']} | {r['tokens']} | {r['max_rss_mb']:.0f} |"
        )

    r = measure("load")
    print("\n## Demo dataset load (devkit, v1.0-mini, already unpacked)\n")
    print("| NuScenes | PredictHelper | NuScenesMap | total | max RSS MB |")
    print("|---|---|---|---|---|")
    print(
        f"| {r['nuscenes_s']:.2f} s | {r['helper_s']:.2f} s | {r['map_s']:.2f} s | {r['seconds']:.2f} s | {r['max_rss_mb']:.0f} |"
    )

    stock, light = measure("offroad_stock"), measure("offroad_light")
    print("\n## OffRoadRate construction on the demo town\n")
    print("| metric | seconds | max RSS MB |")
    print("|---|---|---|")
    print(f"| devkit OffRoadRate | {stock['seconds']:.2f} | {stock['max_rss_mb']:.0f} |")
    print(f"| LightOffRoadRate | {light['seconds']:.2f} | {light['max_rss_mb']:.0f} |")
    print(
        f"| ratio stock / light | {stock['seconds'] / light['seconds']:.0f}x | {stock['max_rss_mb'] / light['max_rss_mb']:.1f}x |"
    )


if __name__ == "__main__":
    main()
