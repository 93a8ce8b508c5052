from __future__ import annotations

import pytest
from nuscenes.eval.prediction.splits import get_prediction_challenge_split

from xhgp.data.nuscenes import SceneExtractor


@pytest.fixture(scope="session")
def demo_extractor(demo_nusc) -> SceneExtractor:
    return SceneExtractor(demo_nusc)


@pytest.fixture(scope="session")
def demo_tokens(demo_root) -> list[str]:
    return get_prediction_challenge_split("mini_train", dataroot=str(demo_root))


@pytest.fixture(scope="session")
def demo_scenes(demo_extractor, demo_tokens):
    return [demo_extractor.scene(t) for t in demo_tokens[::40]]
