"""Where a checkpoint's reaction to an edit that should change nothing comes from: for one variant of a study
file (default: faithfulness-demo's car stopped behind), per sample the predicted change of expected speed at
3 s and 6 s against its noise floor (the largest change at other run seeds, as `xhgp cf faithfulness`
takes it), and how far the traversals the policy samples moved (total variation between the factual and the
counterfactual distribution over distinct paths) against how far they move between run seeds alone. A
change outside the noise with the traversals inside theirs comes from the trajectories (the encoding the
decoder reads), one with the traversals outside from the policy. With `--channels` (a checkpoint), the
counterfactual again with the edited agents' edges of one relation removed from the graph (vehicle-to-lane,
vehicle-to-vehicle, both with pedestrian-to-vehicle): which relation carries the reaction. Every sample the
edit compiles on is counted (no re-simulation: the faithfulness report keeps only those whose simulated
change is nil, most of them for these edits).

    python benchmarks/investigations/no_effect_changes.py --checkpoint outputs/ck/G-remade.pt \
        --variant stopped_behind --channels
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import torch
from study_variant import variant_and_predictor, variant_parser

from runner.factual_and_variants import predict_factual_and_variants
from runner.studies.faithfulness import NOISE_SEEDS, STEPS
from xhgp.graph import build_heterograph, keep_edges, node_ids
from xhgp.graph_schema import NODE_TYPES
from xhgp.inference.predict import InferenceInput, predict_samples
from xhgp.metrics.prediction_measures import mean_speed
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint

CHANNELS = {  # what `--channels` removes of the edited agents' edges
    "vehicle-to-lane": ("v2l",),
    "vehicle-to-vehicle": ("v2v",),
    "all three relations": ("v2l", "v2v", "p2v"),
}


def expected_speed(prediction) -> np.ndarray:
    """[12] m/s, probability-weighted over the modes."""
    return mean_speed(np.asarray(prediction.modes, float), np.asarray(prediction.probabilities, float))


def traversal_distance(a, b) -> float:
    """Total variation between two predictions' distributions over distinct sampled paths (0 same, 1 apart)."""
    pa = Counter({path: n / a.samples for path, n in a.traversals})
    pb = Counter({path: n / b.samples for path, n in b.traversals})
    return 0.5 * sum(abs(pa[k] - pb[k]) for k in set(pa) | set(pb))


def without_edges(compiled, relations: tuple[str, ...]) -> InferenceInput:
    """The counterfactual of a compiled variant with every edge of `relations` that starts or ends at an
    agent the edit inserted or moved removed (its nodes stay), keyed by the factual's stream."""
    graph = build_heterograph(compiled.scene)
    ids = node_ids(compiled.scene)
    edited = {nt: [i for i, t in enumerate(ids[nt]) if t in compiled.edited_agents] for nt in NODE_TYPES}
    for src, rel, dst in graph.edge_types:
        if rel not in relations:
            continue
        store = graph[src, rel, dst]
        keep = torch.ones(store.edge_index.shape[1], dtype=torch.bool)
        for i in edited[src]:
            keep &= store.edge_index[0] != i
        for i in edited[dst]:
            keep &= store.edge_index[1] != i
        keep_edges(store, keep)
    return InferenceInput(compiled.scene, graph=graph, stream=compiled.base.token)


def main() -> None:
    parser = variant_parser(__doc__, "a checkpoint (or any predictor spec)", "stopped_behind")
    parser.add_argument("--channels", action="store_true", help="also with the edited agents' edges removed")
    args = parser.parse_args()
    spec, _, vid, compiled, predictor = variant_and_predictor(parser, args)
    bases = {c.base.token: c.base for c in compiled}
    noise_seeds = [spec.model_seed + 1 + k for k in range(NOISE_SEEDS)]
    paired = predict_factual_and_variants(predictor, bases, compiled, spec.model_seed, noise_seeds, chunk=32)
    steps = list(STEPS.values())
    factual_speed = {token: expected_speed(p) for token, p in paired.factual.items()}
    rows = []
    for c, cf in zip(compiled, paired.variants, strict=True):
        factual = paired.factual[c.base.token]
        noise = [n[c.base.token] for n in paired.noise]
        base = factual_speed[c.base.token]
        change = np.abs(expected_speed(cf) - base)[steps]
        floor = np.max([np.abs(expected_speed(n) - base)[steps] for n in noise], axis=0)
        moved = traversal_distance(factual, cf)
        noise_moved = max(traversal_distance(factual, n) for n in noise)
        rows.append((*change, *floor, moved, noise_moved))
    a = np.array(rows, float)
    change, floor, moved, noise_moved = a[:, :2], a[:, 2:4], a[:, 4], a[:, 5]
    within = np.all(change <= floor + 1e-9, axis=1)
    paths_moved = moved > noise_moved + 1e-9
    print(f"{vid}: {len(a)} samples, {args.checkpoint}")
    for k, label in enumerate(STEPS):
        q = np.quantile(change[:, k], [0.5, 0.9])
        f = np.quantile(floor[:, k], [0.5, 0.9])
        print(
            f"  |change| at {label}: median {q[0]:.3f}, 90 % {q[1]:.3f} m/s; noise floor median {f[0]:.3f}, "
            f"90 % {f[1]:.3f} m/s"
        )
    print(f"  within the noise floor at 3 s and 6 s: {within.mean():.0%}")
    ratio = np.max(change / np.maximum(floor, 1e-6), axis=1)[~within]
    if len(ratio):
        print(
            f"  outside it: {len(ratio)} samples, their change / floor median {np.median(ratio):.1f}x, "
            f"under 2x {np.mean(ratio < 2):.0%}"
        )
    print(
        f"  traversals moved beyond the seeds' own spread: {paths_moved.mean():.0%} of samples "
        f"(median distance {np.median(moved):.3f}, the seeds' {np.median(noise_moved):.3f})"
    )
    for label, sel in (("within the noise", within), ("outside it", ~within)):
        if sel.any():
            print(f"    {label}: {sel.sum()} samples, traversals moved in {paths_moved[sel].mean():.0%}")
    if args.channels:
        model, _ = load_checkpoint(resolve_checkpoint(args.checkpoint))
        model.eval()
        print("  the edited agents' edges removed:")
        for label, relations in CHANNELS.items():
            inputs = [without_edges(c, relations) for c in compiled]
            cut = predict_samples(model, inputs, spec.model_seed, spec.samples_per_prediction)
            cut_change = np.array(
                [
                    np.abs(expected_speed(p) - factual_speed[c.base.token])[steps]
                    for c, p in zip(compiled, cut, strict=True)
                ]
            )
            inside = np.all(cut_change <= floor + 1e-9, axis=1)
            print(
                f"    {label:20s} within the noise floor {inside.mean():4.0%}, median |change| at 6 s "
                f"{np.median(cut_change[:, 1]):.3f} m/s"
            )


if __name__ == "__main__":
    main()
