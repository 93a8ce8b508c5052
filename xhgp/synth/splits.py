"""Official nuScenes scene names for each prediction split.

The devkit only knows its 1000 hard-coded scene names (`nuscenes.utils.splits`), and silently ignores any
other name, so the town's scenes borrow them. The prediction splits are derived as the devkit does:
`train` = train[200:], `train_val` = train[:200], `val`, and the mini splits. The mini names also belong
to `train`, `train_val` or `val` (as in real nuScenes): a town with mini scenes has them in those splits
too. Names for the big splits are taken from the lists skipping every mini name.
"""

from __future__ import annotations

from nuscenes.utils.splits import create_splits_scenes

from xhgp.constants import PREDICTION_SPLITS
from xhgp.errors import UserError

SPLITS = ("train", "train_val", "val", "mini_train", "mini_val")  # the order names are handed out
assert set(SPLITS) == set(PREDICTION_SPLITS)


def _split_names() -> dict[str, list[str]]:
    scenes = create_splits_scenes()
    mini = set(scenes["mini_train"]) | set(scenes["mini_val"])
    return {
        "train": [n for n in scenes["train"][200:] if n not in mini],
        "train_val": [n for n in scenes["train"][:200] if n not in mini],
        "val": [n for n in scenes["val"] if n not in mini],
        "mini_train": list(scenes["mini_train"]),
        "mini_val": list(scenes["mini_val"]),
    }


def assign_scene_names(counts: dict[str, int]) -> list[tuple[str, str]]:
    """[(split, scene name)] for the requested number of scenes per split, in a fixed order."""
    names = _split_names()
    out = []
    for split in SPLITS:
        n = counts.get(split, 0)
        if n < 0:
            raise UserError(f"--{split.replace('_', '-')}-scenes must be >= 0, got {n}")
        if n > len(names[split]):
            raise UserError(
                f"split {split} has only {len(names[split])} official scene names; asked for {n} scenes"
            )
        out += [(split, name) for name in names[split][:n]]
    return out
