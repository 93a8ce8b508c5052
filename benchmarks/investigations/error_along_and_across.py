"""Where a checkpoint's displacement error goes: along the recorded path (too fast, too slow) or across it
(the wrong lane, a corner cut), for the mode of the five most likely nearest to the recorded future (the
one minADE_5 scores), split by what the recorded car did.

    python benchmarks/investigations/error_along_and_across.py --checkpoint xhgp-town \
        --checkpoint outputs/car-following-leader-motion-balanced/best.pt --dataroot data/town-train --split val

For each sample, each future step's error vector (predicted minus recorded, metres, agent frame) is split
on the recorded future's own direction at that step: `along` (signed, + ahead of the recorded car) and
`across` (unsigned). Printed per checkpoint: mean minADE_5, mean |along| and |across| over the 12 steps,
mean along at 6 s (signed: negative = the mode is behind, too slow), by the recorded manoeuvre (stop,
straight, left, right; `xhgp.metrics.prediction_measures.manoeuvre`).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
from split_samples import split_arguments, split_scenes

from xhgp.inference import predict_samples
from xhgp.metrics.prediction_measures import manoeuvre
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint

TOP = 5


def split_error(
    modes: np.ndarray, probabilities: np.ndarray, truth: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray]:
    """(minADE_5, along [12] signed m, across [12] m) of the best of the TOP most likely modes [K, 12, 2]
    against the recorded future [12, 2]."""
    top = np.argsort(-probabilities)[:TOP]
    ade = np.linalg.norm(modes[top] - truth[None], axis=-1).mean(axis=1)
    best = modes[top[int(np.argmin(ade))]]
    previous = np.concatenate([np.zeros((1, 2)), truth[:-1]])
    direction = truth - previous
    norm = np.linalg.norm(direction, axis=1, keepdims=True)
    forward = np.where(norm > 0.05, direction / np.maximum(norm, 1e-9), np.array([[0.0, 1.0]]))
    error = best - truth
    along = (error * forward).sum(axis=1)
    across = np.abs(error[:, 0] * forward[:, 1] - error[:, 1] * forward[:, 0])
    return float(ade.min()), along, across


def main() -> None:
    args = split_arguments(__doc__.split("\n\n")[0]).parse_args()
    scenes = split_scenes(args)
    kinds = [manoeuvre(s.focal.future) for s in scenes]
    print(
        f"{len(scenes)} samples of {args.split}: "
        + ", ".join(f"{k} {kinds.count(k)}" for k in sorted(set(kinds)))
    )
    print("| checkpoint | manoeuvre | samples | minADE_5 | mean abs along | mean across | along at 6 s |")
    print("|---|---|---|---|---|---|---|")
    for name in args.checkpoint:
        model, _ = load_checkpoint(resolve_checkpoint(name))
        model.eval()
        predictions = predict_samples(model, scenes, seed=0)
        rows = defaultdict(list)
        for scene, kind, p in zip(scenes, kinds, predictions, strict=True):
            result = split_error(
                np.asarray(p.modes, float), np.asarray(p.probabilities, float), scene.focal.future
            )
            rows[kind].append(result)
            rows["all"].append(result)
        for kind in ["all", *sorted(k for k in rows if k != "all")]:
            r = rows[kind]
            ade = np.mean([x[0] for x in r])
            along = np.mean([np.abs(x[1]).mean() for x in r])
            across = np.mean([x[2].mean() for x in r])
            final = np.mean([x[1][-1] for x in r])
            print(f"| {name} | {kind} | {len(r)} | {ade:.3f} | {along:.3f} | {across:.3f} | {final:+.3f} |")


if __name__ == "__main__":
    main()
