"""The shipped demo: compact, 10 mini scenes, and it really contains the paper's situations."""

from __future__ import annotations

from nuscenes.eval.prediction.splits import get_prediction_challenge_split

from xhgp.data.demo import DEMO_ARCHIVE
from xhgp.synth.situations import SITUATIONS, DatasetView, find_situations

MAX_ARCHIVE_BYTES = 8 * 1024 * 1024


def test_archive_is_within_budget():
    assert DEMO_ARCHIVE.stat().st_size <= MAX_ARCHIVE_BYTES


def test_ten_scenes_in_the_mini_splits(demo_root, demo_nusc):
    assert len(demo_nusc.scene) >= 10
    train = get_prediction_challenge_split("mini_train", dataroot=str(demo_root))
    val = get_prediction_challenge_split("mini_val", dataroot=str(demo_root))
    assert len(train) > 100 and len(val) > 10
    scenes = {demo_nusc.get("sample", t.split("_")[1])["scene_token"] for t in train + val}
    assert len(scenes) >= 10


def test_demo_contains_every_situation(demo_root, demo_nusc):
    view = DatasetView.open(demo_nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=str(demo_root))
    found = find_situations(view, tokens)
    for name in SITUATIONS:
        assert found[name], f"no {name} in the demo's mini_train split"
