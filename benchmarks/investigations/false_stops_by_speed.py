"""Where a checkpoint's false stops come from: split by the focal car's speed now, next to what the recorded
traffic of the same split does from that speed, and how well the model tells a car that will stop from one
that will not.

    python benchmarks/investigations/false_stops_by_speed.py --checkpoint xhgp-town --dataroot data/town-train --split val

Printed per checkpoint, on every `--every`-th sample of the split:
- by speed now (m/s): the samples, the recorded share moving faster than 5 m/s and slower than 1 m/s at 6 s,
  and on the moving ones the probability on stopping (the false stops of `xhgp eval`) and its share of all;
- the false stops of a predictor that knows only the speed now and the split's own recorded share stopping
  from that speed (fitted on the very samples it is scored on: a generous reference, not a model);
- the separation (AUC, moving against stopped cars) of the probability on stopping, of the share of the
  sampled trajectories that stop and, for a model with a stop head, of the head's own P(stop);
- for a model that names the agent in the way of its modes, the false stops by the nuScenes attribute of the
  agent leading the most likely mode (`AgentState.attribute`; "no leader" where none leads it).
"""

from __future__ import annotations

import numpy as np
import torch
from split_samples import split_arguments, split_scenes

from xhgp.constants import MOVING_MPS, STOPPED_MPS
from xhgp.inference import predict_samples
from xhgp.metrics.false_stops import speed_at_end
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.model.stop_calibration import speed_at_horizon

SPEED_BINS = ((0.0, 1.0), (1.0, 3.0), (3.0, 6.0), (6.0, 9.0), (9.0, np.inf))


def auc(positive: np.ndarray, negative: np.ndarray) -> float:
    """P(a positive scores above a negative), ties half."""
    if not len(positive) or not len(negative):
        return float("nan")
    greater = (positive[:, None] > negative[None, :]).mean()
    return float(greater + 0.5 * (positive[:, None] == negative[None, :]).mean())


def top_leader_attribute(prediction, scene) -> str:
    """The attribute of the agent leading `prediction`'s most likely mode ("no leader", "(unknown)")."""
    leaders = prediction.mode_leaders
    top = leaders[int(np.argmax(prediction.probabilities))] if leaders else None
    if top is None:
        return "no leader"
    attribute = {a.instance_token: a.attribute for a in scene.agents}.get(top.agent, "")
    return attribute or "(unknown)"


def per_sample(model, scenes) -> dict[str, np.ndarray]:
    """Each sample's probability on stopping modes, share of stopping samples, head's path-weighted P(stop)
    (NaN without a stop head) and the attribute of the agent leading its most likely mode."""
    forwards = []
    predictions = predict_samples(model, scenes, seed=0, forwards=forwards)
    leader = np.array([top_leader_attribute(p, s) for p, s in zip(predictions, scenes, strict=True)])
    stop_p = np.array(
        [
            float(np.asarray(p.probabilities)[speed_at_end(np.asarray(p.modes, float)) < STOPPED_MPS].sum())
            for p in predictions
        ]
    )
    share, head = [], []
    for f in forwards:
        out = f.output
        stops = speed_at_horizon(out.trajectories) < STOPPED_MPS  # [B, S]
        share += stops.float().mean(1).tolist()
        if out.stop_logits is None:
            head += [float("nan")] * stops.shape[0]
        else:  # the head's P(stop) of each sample's path, averaged over the samples
            q = torch.sigmoid(out.stop_logits)[out.paths.inverse]
            head += q.mean(1).tolist()
    return {"stop_p": stop_p, "share": np.array(share), "head": np.array(head), "leader": leader}


def main() -> None:
    args = split_arguments(__doc__.split("\n\n")[0]).parse_args()
    scenes = split_scenes(args)
    now = np.array([float(s.focal.history[-1, 2]) for s in scenes])
    at_6 = np.array([speed_at_end(np.asarray(s.focal.future, float)) for s in scenes])
    moving, stopped = at_6 > MOVING_MPS, at_6 < STOPPED_MPS
    bins = [(now >= lo) & (now < hi) for lo, hi in SPEED_BINS]
    reference = np.zeros(len(scenes))
    for b in bins:
        reference[b] = stopped[b].mean() if b.any() else 0.0
    print(f"{len(scenes)} samples of {args.split}: {moving.sum()} moving, {stopped.sum()} stopped at 6 s")
    print(
        f"a predictor knowing only the speed now (the split's own share stopping from it): false stops "
        f"{reference[moving].mean():.3f}"
    )
    for name in args.checkpoint:
        model, _ = load_checkpoint(resolve_checkpoint(name))
        found = per_sample(model.eval(), scenes)
        stop_p = found["stop_p"]
        print(f"\n{name}: false stops {stop_p[moving].mean():.3f}")
        print(
            "| speed now (m/s) | samples | recorded moving / stopped at 6 s | false stops | share of them |"
        )
        print("|---|---|---|---|---|")
        total = stop_p[moving].sum()
        for (lo, hi), b in zip(SPEED_BINS, bins, strict=True):
            on = b & moving
            if not b.any():
                continue
            fs = stop_p[on].mean() if on.any() else float("nan")
            print(
                f"| {lo:g}-{hi:g} | {b.sum()} | {moving[b].mean():.2f} / {stopped[b].mean():.2f} | {fs:.3f} | "
                f"{stop_p[on].sum() / max(total, 1e-12):.0%} |"
            )
        separation = ", ".join(
            f"{label} {auc(found[key][stopped], found[key][moving]):.3f}"
            for key, label in (("stop_p", "probability on stopping"), ("share", "stopping samples"))
            + ((("head", "stop head"),) if not np.isnan(found["head"]).all() else ())
        )
        print(f"AUC stopped against moving: {separation}")
        if (found["leader"] != "no leader").any():
            print("| leader of the most likely mode | moving samples | false stops | share of them |")
            print("|---|---|---|---|")
            for attribute in sorted(set(found["leader"][moving])):
                on = moving & (found["leader"] == attribute)
                print(
                    f"| {attribute} | {on.sum()} | {stop_p[on].mean():.3f} | "
                    f"{stop_p[on].sum() / max(total, 1e-12):.0%} |"
                )


if __name__ == "__main__":
    main()
