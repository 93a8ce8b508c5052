"""Whether a checkpoint's leader-motion head predicts what the agent leading its most likely mode does: for
one variant of a study file (default: faithfulness-demo's leader removed), on the factual and on the
counterfactual side, the agent in the way of the most likely mode, its speed now, the acceleration the head
predicts for it and the one its future realises (`leader_motion_loss.realised_acceleration`: the recorded
future on the factual side, the re-simulated one on the counterfactual side), split by whether the agent
stands now (or none leads), with the focal car's predicted and simulated change of speed in each group. A model whose modes stay behind a queue predicted to stand, where the re-simulated queue drives
off, cannot show the speed the edit gives back.

    python benchmarks/investigations/leader_motion_in_simulation.py --checkpoint outputs/ck/G-remade.pt
"""

from __future__ import annotations

import numpy as np
import torch
from study_variant import variant_and_predictor, variant_parser

from runner.factual_and_variants import predict_factual_and_variants
from runner.ground_truth import SIMULATED, ground_truths
from xhgp.metrics.prediction_measures import mode_speeds
from xhgp.model.leader_motion_loss import realised_acceleration
from xhgp.resim.resimulate import Resimulator
from xhgp.synth.resim_bundle import open_bundle

STANDING_MPS = 0.5  # a leader slower than this now stands
SIX_S = 11  # future step index at 6 s


def expected_speed_6s(prediction) -> float:
    """The probability-weighted speed of a prediction's modes at 6 s (m/s)."""
    speeds = mode_speeds(np.asarray(prediction.modes, float))[:, SIX_S]
    return float((np.asarray(prediction.probabilities, float) * speeds).sum())


def leader_row(prediction, futures: dict[str, np.ndarray], pedestrians: set[str]) -> tuple | None:
    """(speed now m/s, predicted m/s^2, realised m/s^2) of the vehicle leading `prediction`'s most likely
    mode, when one leads it and its future is known at every step; else None."""
    top = prediction.mode_leaders[int(np.argmax(prediction.probabilities))]
    if top is None or top.agent in pedestrians:
        return None
    future = futures.get(top.agent)
    if future is None or not np.isfinite(future).all():
        return None
    realised = realised_acceleration(
        torch.as_tensor(future, dtype=torch.float32)[None], torch.tensor([top.speed_mps])
    )
    return top.speed_mps, top.acceleration_mps2, float(realised[0])


def main() -> None:
    parser = variant_parser(__doc__, "a checkpoint that predicts its leaders' motion", "remove_leader")
    args = parser.parse_args()
    spec, dataset, vid, compiled, predictor = variant_and_predictor(parser, args)
    bases = {c.base.token: c.base for c in compiled}
    paired = predict_factual_and_variants(predictor, bases, compiled, spec.model_seed, chunk=32)
    root = dataset.nusc.dataroot
    bundle = open_bundle(root)
    with Resimulator(bundle) as resim:
        truths = ground_truths(compiled, {root: bundle}, {root: resim}, progress=True)
    sides: dict[str, list[tuple]] = {"factual (recorded)": [], "counterfactual (re-simulated)": []}
    for c, cf, truth in zip(compiled, paired.variants, truths, strict=True):
        if not cf.mode_leaders:
            parser.error(f"{args.checkpoint} reports no agent in the way per mode (the paper's decoder)")
        if truth.source != SIMULATED:
            continue
        walkers = {a.instance_token for a in c.base.agents if a.category.startswith("human")}
        recorded = dataset.extractor.recorded_agent_futures(c.base)
        factual = paired.factual[c.base.token]
        change = (
            expected_speed_6s(cf) - expected_speed_6s(factual),
            truth.speed[SIX_S] - truth.recorded_speed[SIX_S],
        )
        for side, prediction, futures in (
            ("factual (recorded)", factual, recorded),
            ("counterfactual (re-simulated)", cf, truth.agent_futures or {}),
        ):
            row = leader_row(prediction, futures, walkers)
            sides[side].append((*(row or (np.nan,) * 3), *change))
    print(f"{vid}: {len(compiled)} samples, {args.checkpoint}")
    print(
        "  by the vehicle leading the most likely mode: samples, its speed now, its predicted -> realised "
        "acceleration; the focal car's predicted / simulated change of speed at 6 s"
    )
    for side, rows in sides.items():
        a = np.array(rows, float).reshape(-1, 5)
        groups = (
            ("standing", a[:, 0] < STANDING_MPS),
            ("moving", a[:, 0] >= STANDING_MPS),
            ("none", np.isnan(a[:, 0])),
        )
        for label, mine in groups:
            if not mine.any():
                continue
            r = a[mine]
            leader = "-"
            if label != "none":
                leader = (
                    f"{r[:, 0].mean():5.2f} m/s  {r[:, 1].mean():+5.2f} -> {r[:, 2].mean():+5.2f} m/s^2 "
                    f"(realised > 0.5: {np.mean(r[:, 2] > 0.5):3.0%})"
                )
            print(
                f"    {side:30s} {label:8s} {mine.sum():4d}  {leader:47s}  {r[:, 3].mean():+5.2f} / "
                f"{r[:, 4].mean():+5.2f} m/s"
            )


if __name__ == "__main__":
    main()
