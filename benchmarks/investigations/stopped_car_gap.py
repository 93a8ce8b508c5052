"""Where the stopped car's missing slowing goes: a checkpoint's factual prediction against the recorded
future, its counterfactual prediction against the re-simulated one, and the counterfactual's probability
split by what holds each mode, on the stopped-car variant of a faithfulness study.

    python benchmarks/investigations/stopped_car_gap.py --checkpoint outputs/yielding-until-clear-then-stop-head/best.pt

The study's `stopped_ahead` edit puts the car on the focal car's recorded path (`dsl/placement.py`: the walk
follows the recorded traversal), so the re-simulated car, which keeps its route, meets it; a predictor
that does not know the route spreads its modes over the paths it might take. Printed (means over the
samples the town re-simulates): the recorded and predicted speed at 6 s of the factual sample, the
simulated and predicted speed of the counterfactual, and the counterfactual's probability on modes held by
the inserted car (its first or binding agent in the way), on modes that stop without it, and on modes
that move with another agent or nobody in their way. Needs a model that reports its modes' leaders (the
car-following or yielding decoder, or a stop head).
"""

from __future__ import annotations

import argparse

import numpy as np

from dsl.compiler import compile_on
from dsl.study_file import load_study
from runner.ground_truth import SIMULATED, ground_truths
from runner.studies.study import select_samples
from xhgp.data.provider import SceneProvider
from xhgp.inference import predict_samples
from xhgp.metrics.false_stops import STOPPED_MPS, speed_at_end
from xhgp.metrics.prediction_measures import mode_speeds
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.problems import ScenarioError
from xhgp.resim.resimulate import Resimulator
from xhgp.synth.resim_bundle import open_bundle


def simulated_pairs(study: str, variant_prefix: str) -> list:
    """(compiled variant, its re-simulated ground truth) of every sample the variant applies to and the town
    re-simulates."""
    spec = load_study(study)
    provider = SceneProvider()
    dataset = provider.dataset(spec.dataroot, spec.version)
    variant = next(v for vid, v in spec.variants if vid.startswith(variant_prefix))
    compiled = []
    for token in select_samples(spec, provider):
        try:
            compiled.append(compile_on(variant, dataset.scene(token), dataset))
        except ScenarioError:
            continue
    bundle = open_bundle(dataset.nusc.dataroot)
    root = compiled[0].dataset.dataroot
    with Resimulator(bundle) as resim:
        truths = ground_truths(compiled, {root: bundle}, {root: resim})
    return [(c, t) for c, t in zip(compiled, truths, strict=True) if t.source == SIMULATED]


def split(pairs: list, model) -> dict[str, np.ndarray]:
    """Per sample: recorded / predicted factual speed at 6 s, simulated / predicted counterfactual speed, and
    the counterfactual's probability on held, stopping and moving modes."""
    factual = predict_samples(model, [c.base for c, _ in pairs], seed=0)
    counterfactual = predict_samples(model, [c.scene for c, _ in pairs], seed=0)
    names = (
        "recorded",
        "factual",
        "simulated",
        "counterfactual",
        "held",
        "stopping",
        "moving_led",
        "moving_free",
    )
    rows = []
    for (c, truth), f, p in zip(pairs, factual, counterfactual, strict=True):
        if not p.mode_leaders:
            raise SystemExit(
                "this checkpoint reports no mode leaders (the paper's decoder without a stop head)"
            )
        car = next(
            a.instance_token for a in c.scene.agents if c.edited_agents.get(a.instance_token) == "inserted"
        )
        f_speed = mode_speeds(np.asarray(f.modes, float))[:, -1]
        c_speed = mode_speeds(np.asarray(p.modes, float))[:, -1]
        fp, cp = np.asarray(f.probabilities, float), np.asarray(p.probabilities, float)
        held = np.array([m is not None and car in (m.agent, m.binding_agent) for m in p.mode_leaders])
        nobody = np.array([m is None for m in p.mode_leaders])
        stops = c_speed < STOPPED_MPS
        rows.append(
            (
                speed_at_end(np.asarray(c.base.focal.future, float)),
                (fp * f_speed).sum(),
                speed_at_end(np.asarray(truth.future, float)),
                (cp * c_speed).sum(),
                cp[held].sum(),
                cp[~held & stops].sum(),
                cp[~held & ~stops & ~nobody].sum(),
                cp[~held & ~stops & nobody].sum(),
            )
        )
    table = np.array(rows)
    return {name: table[:, i] for i, name in enumerate(names)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", action="append", required=True)
    parser.add_argument("--study", default="scenarios/studies/faithfulness-demo.yaml")
    parser.add_argument("--variant", default="stopped_ahead", help="the study variant's name (its start)")
    args = parser.parse_args()
    pairs = simulated_pairs(args.study, args.variant)
    print(f"{len(pairs)} re-simulated samples of {args.variant}")
    for name in args.checkpoint:
        model, _ = load_checkpoint(resolve_checkpoint(name))
        r = split(pairs, model.eval())
        print(f"\n{name}")
        print(
            f"  speed at 6 s (m/s): factual recorded {r['recorded'].mean():.2f}, predicted "
            f"{r['factual'].mean():.2f}; counterfactual simulated {r['simulated'].mean():.2f}, predicted "
            f"{r['counterfactual'].mean():.2f}"
        )
        print(
            f"  change: simulated {(r['simulated'] - r['recorded']).mean():+.2f}, predicted "
            f"{(r['counterfactual'] - r['factual']).mean():+.2f}"
        )
        print(
            f"  counterfactual probability: held by the inserted car {r['held'].mean():.2f}, stopping without "
            f"it {r['stopping'].mean():.2f}, moving behind another agent {r['moving_led'].mean():.2f}, moving "
            f"with nobody in the way {r['moving_free'].mean():.2f}"
        )
        stopped = r["simulated"] < STOPPED_MPS
        print(
            f"  the simulated car is stopped at 6 s in {stopped.mean():.0%} of the samples; there the "
            f"counterfactual prediction drives {r['counterfactual'][stopped].mean():.2f} m/s, held by the car "
            f"{r['held'][stopped].mean():.2f}"
        )


if __name__ == "__main__":  # the re-simulation's worker processes import this module
    main()
