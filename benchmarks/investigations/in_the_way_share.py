"""Where a car-following checkpoint's reaction to an inserted agent goes: for one variant of a study file
(default: faithfulness-demo's stopped car ahead), the counterfactual probability on modes whose agent in
the way is the inserted agent, those modes' speed at 6 s, and the other modes' - so a shortfall of the
predicted slowing can be told apart: paths that miss the agent (the policy) or modes that see it and do not
brake (the decoder's IDM parameters and residuals). The counterfactual probability is also split four
ways: modes held by the inserted agent (their first or binding agent in the way), modes that stop without
it, and moving modes behind another agent or with nobody in the way. `--simulate` adds the recorded and
the re-simulated speed at 6 s beside the predicted ones (how much of a shortfall is the factual
prediction's own slowness), and splits the samples by what leads the sample's most likely mode. Any
checkpoint that reports its modes' leaders works (the car-following or yielding decoder, or a stop head).

    python benchmarks/investigations/in_the_way_share.py --checkpoint outputs/car-following-paired/last.pt \
        --simulate
"""

from __future__ import annotations

import argparse

import numpy as np
from study_variant import variant_and_predictor, variant_parser

from runner.factual_and_variants import predict_factual_and_variants
from runner.ground_truth import SIMULATED, ground_truths
from xhgp.constants import STOPPED_MPS
from xhgp.metrics.prediction_measures import mode_speeds
from xhgp.resim.resimulate import Resimulator
from xhgp.synth.resim_bundle import open_bundle

SIX_S = 11  # future step index at 6 s
ON_ROUTE_M = 2.5  # a mode whose every point is this near the recorded path's lane poses follows that path


def on_route(scene, modes: np.ndarray) -> np.ndarray:
    """[K] bool: the modes [K, 12, 2] (agent frame) whose every point lies within ON_ROUTE_M of the lane
    poses of the focal car's recorded path (its traversal's nodes)."""
    poses = np.concatenate([scene.lanes[n].poses[:, :2] for n in scene.traversal.node_sequence])
    dist = np.linalg.norm(modes[:, :, None, :] - poses[None, None], axis=-1).min(-1)  # [K, 12]
    return (dist <= ON_ROUTE_M).all(1)


def on_route_speed(scene, prediction) -> tuple[float, float]:
    """(probability on the modes that follow the recorded path, their probability-weighted speed at 6 s;
    NaN when none does)."""
    modes, p = np.asarray(prediction.modes, float), np.asarray(prediction.probabilities, float)
    mine = on_route(scene, modes)
    if not mine.any() or p[mine].sum() <= 0:
        return float(p[mine].sum()), float("nan")
    return float(p[mine].sum()), float((p[mine] * mode_speeds(modes[mine])[:, SIX_S]).sum() / p[mine].sum())


def main() -> None:
    parser = variant_parser(__doc__, "a checkpoint that reports its modes' leaders", "stopped_ahead")
    parser.add_argument("--simulate", action="store_true", help="re-simulate each variant (minutes)")
    args = parser.parse_args()
    rows, leads, vid, motions = _measure(parser, args)
    _print(rows, leads, vid, motions, args)


def _measure(parser: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[np.ndarray, list[str], str]:
    """Per sample: (p blocked by the inserted agent, speed 6 s of those modes, of the others, p led by another
    agent, factual and counterfactual expected speed 6 s, the inserted agent's gap, recorded and simulated
    speed 6 s), what leads each sample's most likely mode, and per counterfactual mode led by a stopped agent
    (the agent is the inserted one, the mode's probability, the leader's predicted acceleration)."""
    spec, dataset, vid, compiled, predictor = variant_and_predictor(parser, args)
    bases = {c.base.token: c.base for c in compiled}
    paired = predict_factual_and_variants(predictor, bases, compiled, spec.model_seed, chunk=32)

    truths = [None] * len(compiled)
    if args.simulate:
        root = dataset.nusc.dataroot
        bundle = open_bundle(root)
        with Resimulator(bundle) as resim:
            truths = ground_truths(compiled, {root: bundle}, {root: resim}, progress=True)

    rows, leads, motions = [], [], []
    for c, cf, truth in zip(compiled, paired.variants, truths, strict=True):
        if not cf.mode_leaders:
            raise SystemExit(f"{args.checkpoint} reports no agent in the way per mode (the paper's decoder)")
        inserted = {t for t, how in c.edited_agents.items() if how == "inserted"}
        factual = paired.factual[c.base.token]
        p = np.asarray(cf.probabilities, float)
        v6 = mode_speeds(np.asarray(cf.modes, float))[:, SIX_S]
        blocked = np.array([m is not None and m.agent in inserted for m in cf.mode_leaders])
        other_leader = np.array([m is not None and m.agent not in inserted for m in cf.mode_leaders])
        held = np.array(
            [m is not None and bool({m.agent, m.binding_agent} & inserted) for m in cf.mode_leaders]
        )
        nobody = np.array([m is None for m in cf.mode_leaders])
        moving = v6 >= STOPPED_MPS
        fv6 = mode_speeds(np.asarray(factual.modes, float))[:, SIX_S]
        rows.append(
            (
                p[blocked].sum(),
                (p[blocked] * v6[blocked]).sum() / max(p[blocked].sum(), 1e-9) if blocked.any() else np.nan,
                (p[~blocked] * v6[~blocked]).sum() / max(p[~blocked].sum(), 1e-9)
                if (~blocked).any()
                else np.nan,
                p[other_leader].sum(),
                (np.asarray(factual.probabilities, float) * fv6).sum(),
                (p * v6).sum(),
                np.mean([m.gap_m for m in cf.mode_leaders if m is not None and m.agent in inserted])
                if blocked.any()
                else np.nan,
                truth.recorded_speed[SIX_S] if truth is not None and truth.source == SIMULATED else np.nan,
                truth.speed[SIX_S] if truth is not None and truth.source == SIMULATED else np.nan,
                p[held].sum(),
                p[~held & ~moving].sum(),
                p[~held & moving & ~nobody].sum(),
                p[~held & moving & nobody].sum(),
                *on_route_speed(c.base, factual),
                *on_route_speed(c.base, cf),
                p[~held & moving & on_route(c.base, np.asarray(cf.modes, float))].sum(),
            )
        )
        for m, share in zip(cf.mode_leaders, p, strict=True):
            if m is not None and m.speed_mps < 0.5:
                motions.append((m.agent in inserted, share, m.acceleration_mps2))
        top = cf.mode_leaders[int(np.argmax(p))]
        leads.append("none" if top is None else "inserted" if top.agent in inserted else "another agent")
    return np.array(rows, float), leads, vid, np.array(motions, float).reshape(-1, 3)


def _print(a: np.ndarray, leads: list[str], vid: str, motions: np.ndarray, args: argparse.Namespace) -> None:
    print(f"{vid}: {len(a)} samples, {args.checkpoint}")
    print(f"  factual expected speed at 6 s       {np.nanmean(a[:, 4]):6.2f} m/s")
    print(f"  counterfactual expected speed 6 s   {np.nanmean(a[:, 5]):6.2f} m/s")
    print(
        f"  p on modes blocked by the inserted  {np.mean(a[:, 0]):6.1%} (samples with none: {np.mean(a[:, 0] == 0):.0%})"
    )
    print(f"  p on modes led by another agent     {np.mean(a[:, 3]):6.1%}")
    print(
        f"  speed 6 s of blocked modes          {np.nanmean(a[:, 1]):6.2f} m/s (gap now {np.nanmean(a[:, 6]):.1f} m)"
    )
    print(f"  speed 6 s of the other modes        {np.nanmean(a[:, 2]):6.2f} m/s")
    print(
        f"  p held by it (first or binding agent) {np.mean(a[:, 9]):.1%}; stopping without it "
        f"{np.mean(a[:, 10]):.1%}; moving behind another agent {np.mean(a[:, 11]):.1%}; moving, nobody in "
        f"the way {np.mean(a[:, 12]):.1%} (of these moving modes not held, {np.mean(a[:, 17]):.1%} follow the "
        "recorded path)"
    )
    for inserted, label in ((1.0, "the inserted agent"), (0.0, "another agent")):
        mine = motions[:, 0] == inserted
        if mine.any() and np.any(motions[mine, 2] != 0):
            w = motions[mine, 1]
            print(
                f"  predicted acceleration of a stopped leader, {label}: "
                f"{np.average(motions[mine, 2], weights=np.maximum(w, 1e-9)):+.2f} m/s^2 "
                f"(probability-weighted over {mine.sum()} modes)"
            )
    both = np.isfinite(a[:, 14]) & np.isfinite(a[:, 16])
    print(
        f"  on the recorded path (modes within {ON_ROUTE_M:g} m of its lanes): probability factual "
        f"{np.mean(a[:, 13]):.1%}, counterfactual {np.mean(a[:, 15]):.1%}; on the {both.sum()} samples with "
        f"such modes in both, their expected speed at 6 s {np.mean(a[both, 14]):.2f} -> {np.mean(a[both, 16]):.2f} m/s"
        + (
            f" (simulated {np.nanmean(a[both, 7]):.2f} -> {np.nanmean(a[both, 8]):.2f})"
            if args.simulate
            else ""
        )
    )
    if not args.simulate:
        return
    known = np.isfinite(a[:, 8])
    print(
        f"  on the {known.sum()} re-simulated samples, speed at 6 s: factual recorded {a[known, 7].mean():.2f}, "
        f"predicted {a[known, 4].mean():.2f}; counterfactual simulated {a[known, 8].mean():.2f}, predicted "
        f"{a[known, 5].mean():.2f} m/s"
    )
    print("  by what leads the most likely mode: samples, speed at 6 s recorded -> simulated, predicted")
    for lead in ("inserted", "another agent", "none"):
        mine = np.array([x == lead for x in leads]) & np.isfinite(a[:, 8])
        if mine.any():
            r = a[mine]
            print(
                f"    {lead:14s} {mine.sum():4d}  {r[:, 7].mean():5.2f} -> {r[:, 8].mean():5.2f} m/s,"
                f"  {r[:, 4].mean():5.2f} -> {r[:, 5].mean():5.2f} m/s"
            )


if __name__ == "__main__":
    main()
