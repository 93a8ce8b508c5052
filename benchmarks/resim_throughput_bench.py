"""Re-simulation throughput of the two big re-simulated jobs, this checkout against another, alternated:

    python benchmarks/resim_throughput_bench.py --tree PATH [--rounds 2] [--train-every 32] [--val-every 32]

- counterfactual training data: `xhgp cf training-data scenarios/training/counterfactuals-dense.yaml
  --variants-per-sample 2 --workers 2` on every `--train-every`-th train sample of the training town (the
  file's own selection thinned), into a fresh folder each run; labelled samples per second of its wall
  time, start-up and packing included;
- counterfactual faithfulness: `xhgp cf faithfulness scenarios/studies/faithfulness.yaml --predictor
  xhgp-town` on every `--val-every`-th val sample; re-simulated (sample, edit) pairs per second of its
  wall time.

`--tree PATH` is another checkout (a `git worktree` of an older commit), run with the same interpreter
(PYTHONPATH); rounds alternate the two so a busy host slows both alike. Both must give the same labels:
the script compares the training data's entries (labelled Scenes, agent futures, refusals) and packed
graphs, and the faithfulness rows, of the two trees.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
TRAINING = ROOT / "scenarios/training/counterfactuals-dense.yaml"
FAITHFULNESS = ROOT / "scenarios/studies/faithfulness.yaml"


def thinned(study: Path, every: int, folder: Path) -> Path:
    """A copy of a study file that keeps every `every`-th of its samples, its dataroot made absolute."""
    spec = yaml.safe_load(study.read_text())
    spec["samples"]["every"] = int(spec["samples"].get("every", 1)) * every
    spec["samples"]["dataroot"] = str((study.parent / spec["samples"]["dataroot"]).resolve())
    spec["name"] = f"{spec['name']}-every-{every}"
    out = folder / study.name
    out.write_text(yaml.safe_dump(spec, sort_keys=False))
    return out


def run(tree: Path, args: list[str]) -> float:
    """Wall seconds of `python -m xhgp.cli ARGS` with `tree` first on the path."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "xhgp.cli", *args], env=env, check=True, cwd=tree, stdout=subprocess.DEVNULL
    )
    return time.perf_counter() - start


def labels(folder: Path) -> dict:
    """{entry file: its text (every variant's labelled Scene and agent futures, or why it was refused)}."""
    out = {}
    for entry in sorted((folder / "entries").glob("*.json.gz")):
        with gzip.open(entry, "rt") as f:
            out[entry.name] = f.read()
    return out


def packed(folder: Path) -> dict:
    """{tensor name: its bytes} of a training-data folder's packed.pt (the graphs training reads)."""
    import torch

    data = torch.load(folder / "packed.pt", weights_only=True)
    return {"tokens": data["tokens"], **{k: v.numpy().tobytes() for k, v in data["data"].items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tree", type=Path, required=True, help="the baseline checkout")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--train-every", type=int, default=16)
    parser.add_argument("--val-every", type=int, default=32)
    args = parser.parse_args()
    trees = {"baseline": args.tree.resolve(), "this": ROOT}
    work = Path(tempfile.mkdtemp(prefix="resim-throughput-"))
    training = thinned(TRAINING, args.train_every, work)
    faithfulness = thinned(FAITHFULNESS, args.val_every, work)
    rates: dict[tuple[str, str], list[float]] = {}
    kept: dict[tuple[str, str], object] = {}
    for round_ in range(args.rounds):
        for name, tree in trees.items() if round_ % 2 == 0 else reversed(trees.items()):
            out = work / f"data-{name}-{round_}"
            seconds = run(
                tree,
                [
                    "cf",
                    "training-data",
                    str(training),
                    "--variants-per-sample",
                    "2",
                    "--workers",
                    "2",
                    "--out",
                    str(out),
                    "--quiet",
                ],
            )
            made = json.loads((out / "summary.json").read_text())["total"]
            rates.setdefault((name, "training data"), []).append(made / seconds)
            kept[name, "training data"] = (labels(out), packed(out))
            print(f"round {round_} {name}: training data {made} samples in {seconds:.1f} s", flush=True)
            shutil.rmtree(out)
            out = work / f"faith-{name}-{round_}"
            seconds = run(
                tree,
                [
                    "cf",
                    "faithfulness",
                    str(faithfulness),
                    "--predictor",
                    "xhgp-town",
                    "--out",
                    str(out),
                    "--quiet",
                ],
            )
            text = (out / "faithfulness.json").read_text()
            rows = json.loads(text)
            count = sum(r["simulated"] for r in rows if r["predictor"] == rows[0]["predictor"])
            rates.setdefault((name, "faithfulness"), []).append(count / seconds)
            kept[name, "faithfulness"] = text
            print(
                f"round {round_} {name}: faithfulness {count} re-simulated pairs in {seconds:.1f} s",
                flush=True,
            )
    print()
    print("| job | baseline per s | this per s | ratio | same results |")
    print("|---|---|---|---|---|")
    for job in ("training data", "faithfulness"):
        base, this = (statistics.median(rates[n, job]) for n in ("baseline", "this"))
        same = kept["baseline", job] == kept["this", job]
        print(f"| {job} | {base:.2f} | {this:.2f} | {this / base:.2f}x | {'yes' if same else 'NO'} |")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
