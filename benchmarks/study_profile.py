"""Where a study's time goes, against the model's own speed on the same inputs:

    python benchmarks/study_profile.py [--samples 120] [--study scenarios/studies/recall-demo.yaml]

The study file's scenarios on the first `--samples` samples of its split (every sample, no `every`), run by
`run_study` in this process (one local worker, so the profile sees the worker and the parent), under
cProfile; its time is split into stages by the cumulative time of the functions that make them
(extraction, compile, graph building, the model, scoring and diffing, the store, the bootstrap). The
baseline in the same run: `predict_samples` at batch 32 on the same inputs (every factual sample and every
compiled variant), predictions/s. The study's evaluations/s over that is the ratio the
study goal in benchmarks/README.md asks to be at least 0.85.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from pathlib import Path

import yaml

from dsl.compiler import compile_on
from dsl.study_file import load_study
from runner.studies.study import run_study, select_samples
from xhgp.data.provider import SceneProvider
from xhgp.inference import InferenceInput, predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint
from xhgp.problems import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
STAGES = (  # (stage, function names whose cumulative time is the stage's; the first match in the profile)
    ("extraction (Dataset.scene)", ("scene",), "provider.py"),
    ("compile (compile_on)", ("compile_on",), "compiler.py"),
    ("graph building (build_heterograph)", ("build_heterograph",), "graph.py"),
    ("the model (forward_pass)", ("forward_pass",), "predict.py"),
    ("typed predictions (to_predictions)", ("_predictions", "to_predictions"), "predict.py"),
    ("scoring (scored)", ("scored",), "diff.py"),
    ("diff (diff)", ("diff",), "diff.py"),
    ("store (ResultStore.write)", ("write", "write_rows", "add"), "store.py"),
    ("bootstrap (aggregate)", ("aggregate",), "aggregate.py"),
)


def _study_of(path: Path, samples: int, folder: Path) -> Path:
    doc = yaml.safe_load(path.read_text())
    doc["samples"] = {k: v for k, v in doc["samples"].items() if k not in ("every", "limit")}
    doc["samples"]["limit"] = samples
    if doc["samples"].get("dataroot") and not Path(doc["samples"]["dataroot"]).is_absolute():
        doc["samples"]["dataroot"] = str((path.parent / doc["samples"]["dataroot"]).resolve())
    doc["name"] = f"{doc['name']}-profile"
    out = folder / "study.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def _stage_seconds(stats: pstats.Stats) -> dict[str, float]:
    found: dict[str, float] = {}
    table = stats.stats  # {(file, line, name): (cc, nc, tt, ct, callers)}
    for stage, names, file in STAGES:
        best = 0.0
        for (path, _, name), (_, _, _, cumulative, _) in table.items():
            if name in names and path.endswith(file):
                best = max(best, cumulative)
        found[stage] = best
    return found


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--samples", type=int, default=120)
    parser.add_argument("--study", type=Path, default=ROOT / "scenarios" / "studies" / "recall-demo.yaml")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="study-profile-"))
    path = _study_of(args.study, args.samples, tmp)
    spec = load_study(path)
    provider = SceneProvider()
    dataset = provider.dataset(spec.dataroot, spec.version)
    tokens = select_samples(spec, provider)

    # the baseline: the same inputs through predict_samples at batch 32
    model = load_checkpoint(SHIPPED_CHECKPOINT)[
        0
    ]  # what the study predicts with (no checkpoint: in its file)
    inputs = []
    for token in tokens:
        base = dataset.scene(token)
        inputs.append(InferenceInput(base))
        for _, variant in spec.variants:
            try:
                c = compile_on(variant, base, dataset)
            except ScenarioError:
                continue
            inputs.append(InferenceInput(c.scene, c.graph, stream=token))
    predict_samples(model, inputs[:32], spec.model_seed)  # warm
    t0 = time.perf_counter()
    predict_samples(model, inputs, spec.model_seed, batch_size=32)
    baseline = len(inputs) / (time.perf_counter() - t0)

    profile = cProfile.Profile()
    t0 = time.perf_counter()
    profile.enable()
    result = run_study(path, tmp / "out", progress=False)
    profile.disable()
    seconds = time.perf_counter() - t0
    evaluations = len(result.rows)
    stages = _stage_seconds(pstats.Stats(profile))
    print(
        f"{len(tokens)} samples, {len(spec.variants)} variants: {evaluations} evaluations in {seconds:.1f} s"
    )
    print(
        f"study: {evaluations / seconds:.1f} evaluations/s (profiled); predict_samples at batch 32 on the same"
    )
    print(
        f"{len(inputs)} inputs: {baseline:.1f} predictions/s; ratio {(evaluations / seconds) / baseline:.2f}"
    )
    print("\n| stage | seconds (cumulative, profiled) | share |")
    print("|---|---|---|")
    for stage, s in stages.items():
        print(f"| {stage} | {s:.2f} | {100 * s / seconds:.0f} % |")
    print("\nthe 15 functions of most own time:")
    pstats.Stats(profile).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()
