"""Where Table 3's lane-recall cost goes, and what bridging the gaps lost lane nodes leave gives back
(`model.bridge_lane_gaps_m`, `xhgp/model/lane_gaps.py`).

    python benchmarks/investigations/lane_gaps.py --checkpoint outputs/ck/TDAW.pt --recall 0.95 --bridge 45

On every `--every`-th val sample of the town (the samples of `scenarios/studies/recall-quarter.yaml`, its
seed), the lane-recall variant is predicted by the checkpoint as it is and with the gaps bridged, and the
samples are split by what the edit did to the focal car's recorded lane-graph path (`Scene.traversal`, nodes
compared by their stable keys): nothing lost, the path intact, its start node lost (the car is on no lane),
a later node lost. Printed per group: samples, factual minADE_5, its change with the lanes lost, as it is
and bridged, and the group's share of the whole change. Then, on the complete maps of each `--split`
(DATAROOT:SPLIT, `demo` for the shipped town), how many graphs the bridging changes at all (none, by design).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from dsl.compiler import compile_on
from dsl.study_file import load_study
from runner.diff import scored
from runner.factual_and_variants import predict_factual_and_variants
from runner.studies.study import select_samples
from xhgp.data.provider import SceneProvider
from xhgp.graph import build_heterograph
from xhgp.inference.predictor import XHGPPredictor
from xhgp.metrics.accuracy import AccuracyScorer
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.model.lane_gaps import bridge_lane_gaps
from xhgp.model.xhgp import XHGP

STUDY = "scenarios/studies/recall-quarter.yaml"


def with_bridging(model: XHGP, gap_m: float) -> XHGP:
    """The same weights under the config with `bridge_lane_gaps_m` set."""
    bridged = XHGP(dataclasses.replace(model.config, bridge_lane_gaps_m=gap_m))
    bridged.load_state_dict(model.state_dict())
    return bridged.eval()


def path_group(base, edited) -> str:
    """What the edit did to the focal car's recorded path: `none lost`, `intact`, `start lost`, `later lost`."""
    kept = {n.key for n in edited.lanes}
    if kept >= {n.key for n in base.lanes}:
        return "none lost"
    lost = [base.lanes[i].key not in kept for i in base.traversal.node_sequence]
    if not any(lost):
        return "intact"
    return "start lost" if lost[0] else "later lost"


def recall_groups(checkpoint: str, recall: float, gap_m: float, every: int) -> None:
    spec = load_study(STUDY)
    provider = SceneProvider()
    dataset = provider.dataset(spec.dataroot, spec.version)
    variant = next(v for vid, v in spec.variants if vid.startswith("lanes/") and v.params["recall"] == recall)
    path = resolve_checkpoint(checkpoint)
    model, _ = load_checkpoint(path)
    plain = XHGPPredictor(model.eval(), path, "plain", samples=spec.samples_per_prediction)
    bridged = XHGPPredictor(with_bridging(model, gap_m), path, "bridged", samples=spec.samples_per_prediction)
    scorer = AccuracyScorer(dataset.extractor.helper)
    tokens = select_samples(spec, provider)[:: max(1, every // 4)]  # the study takes every 4th already
    rows = []  # (group, factual, lost as it is, lost bridged)
    for start in range(0, len(tokens), 32):
        bases = {t: dataset.scene(t) for t in tokens[start : start + 32]}
        compiled = [compile_on(variant, base, dataset) for base in bases.values()]
        ade = {}
        for name, predictor in (("plain", plain), ("bridged", bridged)):
            paired = predict_factual_and_variants(predictor, bases, compiled, spec.model_seed)
            ade[name] = [
                scored(c.scene, p, scorer).accuracy["minADE_5"]
                for c, p in zip(compiled, paired.variants, strict=True)
            ]
            if name == "plain":
                ade["factual"] = [
                    scored(b, paired.factual[t], scorer).accuracy["minADE_5"] for t, b in bases.items()
                ]
        for k, c in enumerate(compiled):
            rows.append((path_group(c.base, c.scene), ade["factual"][k], ade["plain"][k], ade["bridged"][k]))
    group = np.array([r[0] for r in rows])
    factual, plain_ade, bridged_ade = (np.array([r[i] for r in rows]) for i in (1, 2, 3))
    print(
        f"{checkpoint}, lane recall {recall:g} ({STUDY}, {len(rows)} samples), gaps bridged up to {gap_m:g} m"
    )
    print(
        f"minADE_5 {factual.mean():.3f}: lanes lost {plain_ade.mean():.3f} ({100 * (plain_ade.mean() / factual.mean() - 1):+.1f} %), "
        f"bridged {bridged_ade.mean():.3f} ({100 * (bridged_ade.mean() / factual.mean() - 1):+.1f} %)"
    )
    print(
        "| the recorded path | samples | factual minADE_5 | change, lanes lost | share | change, bridged | share |"
    )
    print("|---|---|---|---|---|---|---|")
    total_plain, total_bridged = (plain_ade - factual).sum(), (bridged_ade - factual).sum()
    for g in ("none lost", "intact", "start lost", "later lost"):
        m = group == g
        if not m.any():
            continue
        dp, db = (plain_ade - factual)[m], (bridged_ade - factual)[m]
        print(
            f"| {g} | {m.sum()} | {factual[m].mean():.3f} | {dp.mean():+.3f} | {100 * dp.sum() / total_plain:.0f} % "
            f"| {db.mean():+.3f} | {100 * db.sum() / total_bridged:.0f} % |"
        )


def complete_maps_changed(splits: list[str], gap_m: float) -> None:
    provider = SceneProvider()
    for split in splits:
        dataroot, _, name = split.partition(":")
        dataset = provider.dataset(None if dataroot == "demo" else dataroot, None)
        tokens = dataset.splits[name]
        changed = sum(
            bridge_lane_gaps(g, gap_m) is not g for g in (build_heterograph(dataset.scene(t)) for t in tokens)
        )
        print(f"complete maps of {split}: {changed} of {len(tokens)} graphs changed by the bridging")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--checkpoint", required=True, help="a checkpoint file or a shipped checkpoint's name"
    )
    parser.add_argument("--recall", type=float, default=0.95, help="one of the study's lane recalls")
    parser.add_argument("--bridge", type=float, default=45.0, help="bridge_lane_gaps_m, metres")
    parser.add_argument(
        "--every", type=int, default=4, help="every n-th val sample (a multiple of the study's 4)"
    )
    parser.add_argument(
        "--split", action="append", default=[], help="DATAROOT:SPLIT of complete maps to check"
    )
    args = parser.parse_args()
    recall_groups(args.checkpoint, args.recall, args.bridge, args.every)
    complete_maps_changed(args.split, args.bridge)


if __name__ == "__main__":
    main()
