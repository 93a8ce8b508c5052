"""Where Table 3's lane-recall cost goes, and what bridging the gaps lost lane nodes leave gives back
(`model.bridge_lane_gaps_m`, `xhgp/model/lane_gaps.py`).

    python benchmarks/investigations/lane_gaps.py --checkpoint outputs/ck/TDAW.pt --recall 0.95 --bridge 45

On every `--every`-th val sample of the town (the samples of `scenarios/studies/recall-quarter.yaml`, its
seed), the lane-recall variant and its factual sample are predicted by the checkpoint's weights without and
with the gaps bridged, and the samples are split by what the edit did to the focal car's recorded lane-graph
path (`Scene.traversal`, nodes compared by their stable keys): nothing lost, the path intact, its start node
lost (the car is on no lane), a later node lost. Printed per group: samples, factual minADE_5, the change the
lost lanes make without and with the bridges (each against its own factual), and the group's share of the
whole change, and the later-lost paths by what the bridging made of their gap. Then, on the complete maps of each `--split` (DATAROOT:SPLIT, `demo` for the shipped town), how
many graphs the bridging changes at all. `--turns` and `--fill` add `bridge_lost_turns` and `fill_lane_gaps`
to the bridged predictor (the complete maps: `--turns`).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import Counter

import numpy as np

from dsl.compiler import compile_on
from dsl.study_file import load_study
from runner.diff import scored
from runner.factual_and_variants import predict_factual_and_variants
from runner.studies.study import select_samples
from xhgp.data.provider import SceneProvider
from xhgp.graph import build_heterograph
from xhgp.graph_schema import SUCC
from xhgp.inference.predictor import XHGPPredictor
from xhgp.metrics.accuracy import AccuracyScorer
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.model.lane_gap_fill import fill_lane_gaps
from xhgp.model.lane_gaps import bridge_lane_gaps
from xhgp.model.xhgp import XHGP

STUDY = "scenarios/studies/recall-quarter.yaml"


def with_bridging(model: XHGP, gap_m: float, turns: bool = False, fill: bool = False) -> XHGP:
    """The same weights under the config with `bridge_lane_gaps_m` set (0: off, whatever the checkpoint says)
    and `bridge_lost_turns` / `fill_lane_gaps` as asked."""
    rules = {
        "bridge_lane_gaps_m": gap_m,
        "bridge_lost_turns": turns and gap_m > 0,
        "fill_lane_gaps": fill and gap_m > 0,
    }
    bridged = XHGP(dataclasses.replace(model.config, **rules))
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


def later_gap_kind(base, edited, gap_m: float, turns: bool) -> str:
    """For a recorded path that lost a later node: whether the bridge lands on its next perceived node, or why
    not (the path lost its tail, the lost node was a junction's connector, the dead end went elsewhere)."""
    kept = {n.key: i for i, n in enumerate(edited.lanes)}
    keys = [base.lanes[i].key for i in base.traversal.node_sequence]
    cut = next(i for i, k in enumerate(keys) if k not in kept)
    before, after = keys[cut - 1], next((k for k in keys[cut:] if k in kept), None)
    if after is None:
        return "its tail lost"
    bridged = bridge_lane_gaps(build_heterograph(edited), gap_m, turns)
    edges = set(map(tuple, bridged[SUCC].edge_index.T.tolist()))
    if (kept[before], kept[after]) in edges:
        return "bridged onto the path"
    if edited.lanes[kept[before]].successors:
        return "a junction's connector lost"
    return "bridged elsewhere or not at all"


def recall_groups(checkpoint: str, recall: float, gap_m: float, every: int, turns: bool, fill: bool) -> None:
    spec = load_study(STUDY)
    provider = SceneProvider()
    dataset = provider.dataset(spec.dataroot, spec.version)
    variant = next(v for vid, v in spec.variants if vid.startswith("lanes/") and v.params["recall"] == recall)
    path = resolve_checkpoint(checkpoint)
    model, _ = load_checkpoint(path)
    plain = XHGPPredictor(with_bridging(model, 0.0), path, "plain", samples=spec.samples_per_prediction)
    bridged = XHGPPredictor(
        with_bridging(model, gap_m, turns, fill), path, "bridged", samples=spec.samples_per_prediction
    )
    scorer = AccuracyScorer(dataset.extractor.helper)
    tokens = select_samples(spec, provider)[:: max(1, every // 4)]  # the study takes every 4th already
    kinds: Counter = Counter()  # the later-lost paths by what the bridging made of their gap
    rows = []  # (group, factual, lanes lost) without the bridges, then (factual, lanes lost) with them
    for start in range(0, len(tokens), 32):
        bases = {t: dataset.scene(t) for t in tokens[start : start + 32]}
        compiled = [compile_on(variant, base, dataset) for base in bases.values()]
        ade = []
        for predictor in (plain, bridged):
            paired = predict_factual_and_variants(predictor, bases, compiled, spec.model_seed)
            factual = [scored(b, paired.factual[t], scorer).accuracy["minADE_5"] for t, b in bases.items()]
            lost = [
                scored(c.scene, p, scorer).accuracy["minADE_5"]
                for c, p in zip(compiled, paired.variants, strict=True)
            ]
            ade.append((factual, lost))
        for k, c in enumerate(compiled):
            rows.append((path_group(c.base, c.scene), ade[0][0][k], ade[0][1][k], ade[1][0][k], ade[1][1][k]))
            if rows[-1][0] == "later lost":
                kinds[later_gap_kind(c.base, c.scene, gap_m, turns)] += 1
    group = np.array([r[0] for r in rows])
    factual, plain_ade, bridged_factual, bridged_ade = (np.array([r[i] for r in rows]) for i in (1, 2, 3, 4))
    plain_change, bridged_change = plain_ade - factual, bridged_ade - bridged_factual
    print(
        f"{checkpoint}, lane recall {recall:g} ({STUDY}, {len(rows)} samples), gaps bridged up to {gap_m:g} m"
        f"{', lost turns too' if turns else ''}{', filled' if fill else ''}"
    )
    print(
        f"minADE_5 without bridges {factual.mean():.3f} -> {plain_ade.mean():.3f} "
        f"({100 * (plain_ade.mean() / factual.mean() - 1):+.1f} %), bridged {bridged_factual.mean():.3f} -> "
        f"{bridged_ade.mean():.3f} ({100 * (bridged_ade.mean() / bridged_factual.mean() - 1):+.1f} %)"
    )
    print(
        "| the recorded path | samples | factual minADE_5 | change, no bridges | share | change, bridged | share |"
    )
    print("|---|---|---|---|---|---|---|")
    for g in ("none lost", "intact", "start lost", "later lost"):
        m = group == g
        if not m.any():
            continue
        dp, db = plain_change[m], bridged_change[m]
        print(
            f"| {g} | {m.sum()} | {factual[m].mean():.3f} | {dp.mean():+.3f} | "
            f"{100 * dp.sum() / plain_change.sum():.0f} % | {db.mean():+.3f} | {100 * db.sum() / bridged_change.sum():.0f} % |"
        )
    print(
        "later lost, by what the bridging made of the gap:",
        ", ".join(f"{k} {n}" for k, n in kinds.most_common()),
    )


def complete_maps_changed(splits: list[str], gap_m: float, turns: bool, fill: bool) -> None:
    provider = SceneProvider()
    for split in splits:
        dataroot, _, name = split.partition(":")
        dataset = provider.dataset(None if dataroot == "demo" else dataroot, None)
        tokens = dataset.splits[name]
        bridged = filled = 0
        for scene in map(dataset.scene, tokens):
            graph = build_heterograph(scene)
            bridged += bridge_lane_gaps(graph, gap_m, turns) is not graph
            filled += fill and fill_lane_gaps(scene, graph, gap_m, turns, lost_start=True)[0] is not scene
        also = f", {filled} filled (the lost start too)" if fill else ""
        print(f"complete maps of {split}: {bridged} of {len(tokens)} graphs changed by the bridging{also}")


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
    parser.add_argument("--turns", action="store_true", help="bridge_lost_turns as well")
    parser.add_argument("--fill", action="store_true", help="fill_lane_gaps as well")
    args = parser.parse_args()
    recall_groups(args.checkpoint, args.recall, args.bridge, args.every, args.turns, args.fill)
    complete_maps_changed(args.split, args.bridge, args.turns, args.fill)


if __name__ == "__main__":
    main()
