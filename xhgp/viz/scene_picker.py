"""Choosing a representative prediction token to draw when the user names none."""

from __future__ import annotations

import numpy as np
from nuscenes import NuScenes
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.prediction import PredictHelper

from xhgp.constants import PREDICTION_SPLITS
from xhgp.errors import UserError

MIN_FUTURE_TRAVEL_M = 25.0


def pick_token(nusc: NuScenes) -> str:
    """A token whose focal agent drives at least 25 m in its 6 s future, from a roundabout scene if any."""
    helper = PredictHelper(nusc)
    scene_of = {s["token"]: s for s in nusc.scene}
    for split in PREDICTION_SPLITS:
        try:
            tokens = get_prediction_challenge_split(split, dataroot=nusc.dataroot)
        except FileNotFoundError:
            continue
        if not tokens:
            continue

        def in_roundabout_scene(token: str) -> bool:
            scene = scene_of[nusc.get("sample", token.split("_")[1])["scene_token"]]
            return "roundabout" in scene["description"]

        for candidates in ([t for t in tokens if in_roundabout_scene(t)], tokens):
            for token in candidates[len(candidates) // 3 :]:
                future = helper.get_future_for_agent(*token.split("_"), 6, in_agent_frame=True)
                if len(future) and np.hypot(*future[-1]) >= MIN_FUTURE_TRAVEL_M:
                    return token
        return tokens[len(tokens) // 2]
    raise UserError(
        f"{nusc.dataroot}: no prediction tokens in any split (maps/prediction/prediction_scenes.json)"
    )
