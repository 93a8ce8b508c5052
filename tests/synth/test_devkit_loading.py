"""The unmodified nuscenes-devkit loads a freshly generated town: tables, helper, splits, map, metrics."""

from __future__ import annotations

import numpy as np
import pytest
from nuscenes.eval.prediction.compute_metrics import compute_metrics
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.prediction.models.physics import ConstantVelocityHeading, PhysicsOracle
from nuscenes.utils.splits import create_splits_scenes

from tests.conftest import SMALL_TOWN_SCENES
from xhgp.metrics.offroad import light_prediction_config
from xhgp.synth.splits import SPLITS

TABLES = (
    "category",
    "attribute",
    "visibility",
    "instance",
    "sensor",
    "calibrated_sensor",
    "ego_pose",
    "log",
    "scene",
    "sample",
    "sample_data",
    "sample_annotation",
    "map",
)


def test_all_thirteen_tables_load(small_town, small_nusc):
    for name in TABLES:
        assert (small_town / "v1.0-trainval" / f"{name}.json").is_file()
        assert len(getattr(small_nusc, name)) > 0, name
    assert len(small_nusc.scene) == sum(SMALL_TOWN_SCENES.values())
    for scene in small_nusc.scene:
        assert scene["nbr_samples"] == 40
    assert not (small_town / "v1.0-trainval" / "lidarseg.json").exists()


def test_samples_are_two_hertz(small_nusc):
    for scene in small_nusc.scene:
        token, stamps = scene["first_sample_token"], []
        while token:
            sample = small_nusc.get("sample", token)
            stamps.append(sample["timestamp"])
            token = sample["next"]
        assert np.all(np.diff(stamps) == 500_000)


@pytest.mark.parametrize("split", SPLITS)
def test_every_prediction_split_is_populated(small_town, small_nusc, split):
    tokens = get_prediction_challenge_split(split, dataroot=str(small_town))
    assert tokens, split
    official = create_splits_scenes()
    allowed = {"train": official["train"][200:], "train_val": official["train"][:200]}.get(
        split, official.get(split)
    )
    for token in tokens:
        instance, sample = token.split("_")
        scene = small_nusc.get("scene", small_nusc.get("sample", sample)["scene_token"])
        assert scene["name"] in allowed
        assert small_nusc.get("instance", instance)


def test_helper_past_future_and_kinematics(small_town, small_helper):
    tokens = get_prediction_challenge_split("val", dataroot=str(small_town))
    for token in tokens[:: max(1, len(tokens) // 40)]:
        instance, sample = token.split("_")
        past = small_helper.get_past_for_agent(instance, sample, 2, in_agent_frame=True)
        future = small_helper.get_future_for_agent(instance, sample, 6, in_agent_frame=True)
        assert past.shape == (4, 2) and future.shape == (12, 2)
        records = small_helper.get_future_for_agent(instance, sample, 6, in_agent_frame=False, just_xy=False)
        stamps = [small_helper.data.get("sample", r["sample_token"])["timestamp"] for r in records]
        assert np.all(np.diff(stamps) == 500_000)
        for value in (
            small_helper.get_velocity_for_agent(instance, sample),
            small_helper.get_acceleration_for_agent(instance, sample),
            small_helper.get_heading_change_rate_for_agent(instance, sample),
        ):
            assert np.isfinite(value)
        # The agent frame puts the agent's heading on +y: a moving car's recent past lies behind it.
        if small_helper.get_velocity_for_agent(instance, sample) > 3.0:
            assert past[0, 1] < 0


def test_map_queries(small_town, small_map, small_helper):
    token = get_prediction_challenge_split("train", dataroot=str(small_town))[0]
    ann = small_helper.get_sample_annotation(*token.split("_"))
    x, y = ann["translation"][:2]
    found = small_map.get_records_in_radius(
        x, y, 80.0, ["lane", "lane_connector", "ped_crossing", "stop_line"]
    )
    assert found["lane"] and found["lane_connector"]
    closest = small_map.get_closest_lane(x, y, radius=5.0)
    assert closest
    poses = small_map.discretize_lanes([closest], 1.0)[closest]
    assert len(poses) >= 2
    assert min(np.hypot(px - x, py - y) for px, py, _ in poses) < 2.5
    assert isinstance(small_map.get_outgoing_lane_ids(closest), list)


def test_compute_metrics_on_devkit_baselines(small_town, small_helper):
    tokens = get_prediction_challenge_split("mini_train", dataroot=str(small_town))[:60]
    config = light_prediction_config(small_helper)
    results = {}
    for model_cls in (ConstantVelocityHeading, PhysicsOracle):
        model = model_cls(6, small_helper)
        predictions = [model(t).serialize() for t in tokens]
        results[model_cls.__name__] = compute_metrics(predictions, small_helper, config)
    for metrics in results.values():
        for name in ("MinADEK", "MinFDEK", "MissRateTopK_2", "OffRoadRate"):
            values = metrics[name]["RowMean"]
            assert all(np.isfinite(v) for v in values), name
        assert 0.0 <= metrics["OffRoadRate"]["RowMean"][0] <= 1.0
    # The oracle picks the best physics model per agent, constant velocity and heading among them.
    oracle, cvh = (
        results["PhysicsOracle"]["MinADEK"]["RowMean"][0],
        results["ConstantVelocityHeading"]["MinADEK"]["RowMean"][0],
    )
    assert oracle <= cvh + 1e-9
