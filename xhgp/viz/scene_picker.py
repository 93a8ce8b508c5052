"""Choosing a representative prediction token to draw when the user names none."""

from __future__ import annotations

from nuscenes import NuScenes
from nuscenes.eval.prediction.splits import get_prediction_challenge_split

from xhgp.errors import UserError


def pick_token(nusc: NuScenes) -> str:
    """The middle token of the first mini_train scene whose description mentions a roundabout, else any."""
    for split in ("mini_train", "mini_val", "train", "train_val", "val"):
        try:
            tokens = get_prediction_challenge_split(split, dataroot=nusc.dataroot)
        except FileNotFoundError:
            continue
        if not tokens:
            continue
        scene_of = {s["token"]: s for s in nusc.scene}
        preferred = [
            t
            for t in tokens
            if "roundabout" in scene_of[nusc.get("sample", t.split("_")[1])["scene_token"]]["description"]
        ]
        chosen = preferred or tokens
        return chosen[len(chosen) // 2]
    raise UserError(
        f"{nusc.dataroot}: no prediction tokens in any split (maps/prediction/prediction_scenes.json)"
    )
