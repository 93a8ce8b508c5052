"""Where a walker onto the crosswalk slows the focal car, and what a leader-decoder checkpoint makes of it.

    python benchmarks/investigations/walker_beyond_the_leader.py \
        --predictor outputs/yielding-until-clear-queue-then-stop-head/best.pt

Runs one variant of a faithfulness study (default: faithfulness-demo's `pedestrian_crossing`, the walker
inserted on the first crosswalk within 40 m ahead) with its re-simulated futures, and splits its samples by
where the inserted walker is for the checkpoint's counterfactual prediction: it leads modes (the first agent
in the way of some), it stands on the focal lane ahead (|x| < 3 m, y > 0, agent frame) beyond another agent
that leads every mode, or elsewhere. Printed per group: samples, the simulated and predicted change of the
probability-weighted speed at 3 and 6 s (m/s, counterfactual - factual, as `xhgp cf faithfulness` scores
it), the group's share of the simulated change at 6 s and the mean probability on modes whose leader has
the walker beyond it (`ModeLeader.walker_agent`: 0 for a checkpoint that does not look beyond its
leaders), and the factual prediction's probability-weighted speed at 6 s beside the recorded car's (m/s); first the mean simulated change over all the
samples, the faithfulness report's `true_change_6s` for that variant.
"""

from __future__ import annotations

import argparse

import numpy as np
from study_variant import compiled_variant

from runner.ground_truth import SIMULATED
from runner.studies.faithfulness import STEPS, _predict_beside_resimulation
from xhgp.inference.predictor_spec import load_predictor
from xhgp.metrics.prediction_measures import mean_speed
from xhgp.synth.resim_bundle import open_bundle

LANE_HALF_WIDTH_M = 3.0  # |x| below this, ahead of the focal car: on its lane


def _speed_change(counterfactual, factual) -> np.ndarray:
    """[12] m/s: the change of the probability-weighted mode speed, counterfactual - factual."""
    return mean_speed(
        np.asarray(counterfactual.modes, float), np.asarray(counterfactual.probabilities, float)
    ) - (mean_speed(np.asarray(factual.modes, float), np.asarray(factual.probabilities, float)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--predictor", required=True, help="a leader-decoder checkpoint (file or shipped name)"
    )
    parser.add_argument("--study", default="scenarios/studies/faithfulness-demo.yaml")
    parser.add_argument(
        "--variant", default="pedestrian_crossing", help="the study's variant with the walker"
    )
    args = parser.parse_args()

    spec, dataset, _, compiled = compiled_variant(args.study, args.variant)
    predictor = load_predictor(args.predictor, spec.samples_per_prediction)
    bundle = open_bundle(dataset.nusc.dataroot)
    (paired,), truths = _predict_beside_resimulation([predictor], compiled, spec.model_seed, bundle, True)

    rows = []  # (group, simulated [12], predicted [12])
    for c, truth, cf in zip(compiled, truths, paired.variants, strict=True):
        if truth.source != SIMULATED or cf is None:
            continue
        walker = next(a for a in c.scene.agents if c.edited_agents.get(a.instance_token) == "inserted")
        leads = any(m is not None and m.agent == walker.instance_token for m in cf.mode_leaders)
        x, y = walker.position
        on_lane = abs(x) < LANE_HALF_WIDTH_M and y > 0
        led_by_other = bool(cf.mode_leaders) and all(m is not None for m in cf.mode_leaders)
        group = (
            "the walker leads modes"
            if leads
            else "on the lane, beyond an agent leading every mode"
            if on_lane and led_by_other
            else "elsewhere"
        )
        simulated = truth.speed - truth.recorded_speed
        beyond = sum(  # probability on modes whose leader has this walker beyond it
            float(p)
            for m, p in zip(cf.mode_leaders, cf.probabilities, strict=True)
            if m is not None and m.walker_agent == walker.instance_token
        )
        factual = paired.factual[c.base.token]
        factual_speed = mean_speed(np.asarray(factual.modes, float), np.asarray(factual.probabilities, float))
        speeds = (factual_speed[STEPS["6s"]], truth.recorded_speed[STEPS["6s"]])
        rows.append((group, simulated, _speed_change(cf, factual), beyond, speeds))
    if not rows:
        raise SystemExit("no sample with a simulated future")
    total = sum(r[1][STEPS["6s"]] for r in rows)
    print(f"{args.predictor}: {len(rows)} samples; simulated change at 6 s {total / len(rows):+.2f} m/s")
    print(
        "| where the walker is | samples | simulated 3 s / 6 s | predicted 3 s / 6 s | share of the simulated change "
        "| probability on modes whose leader has it beyond | factual speed at 6 s: predicted / recorded |"
    )
    print("|---|---|---|---|---|---|---|")
    for group in ("the walker leads modes", "on the lane, beyond an agent leading every mode", "elsewhere"):
        mine = [r for r in rows if r[0] == group]
        if not mine:
            continue
        sim, pred = np.stack([r[1] for r in mine]), np.stack([r[2] for r in mine])
        s3, s6, p3, p6 = (a[:, STEPS[t]].mean() for a in (sim, pred) for t in ("3s", "6s"))
        share = sim[:, STEPS["6s"]].sum() / total if total else float("nan")
        beyond = np.mean([r[3] for r in mine])
        predicted_now, recorded_now = np.mean([r[4] for r in mine], 0)
        print(
            f"| {group} | {len(mine)} | {s3:+.2f} / {s6:+.2f} | {p3:+.2f} / {p6:+.2f} | {share:.0%} | {beyond:.0%} "
            f"| {predicted_now:.2f} / {recorded_now:.2f} |"
        )


if __name__ == "__main__":
    main()
