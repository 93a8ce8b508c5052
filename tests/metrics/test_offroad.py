"""The light off-road rate equals the devkit's stock metric on the demo town, at a fraction of the memory."""

from __future__ import annotations

import json

import numpy as np
from nuscenes.eval.prediction.data_classes import Prediction
from nuscenes.eval.prediction.metrics import OffRoadRate, RowMean
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.prediction import PredictHelper
from nuscenes.prediction.models.physics import ConstantVelocityHeading, PhysicsOracle

from xhgp.metrics.offroad import LightOffRoadRate, light_prediction_config


def _predictions(helper, tokens):
    out = []
    for model in (ConstantVelocityHeading(6, helper), PhysicsOracle(6, helper)):
        out += [model(t) for t in tokens]
    # Off-road and off-canvas modes too: shifted far away, and negative coordinates.
    base = out[0]
    out.append(Prediction(base.instance, base.sample, base.prediction + 400.0, base.probabilities))
    out.append(Prediction(base.instance, base.sample, base.prediction - 5000.0, base.probabilities))
    return out


def test_light_matches_stock_on_demo_town(demo_root, demo_nusc):
    helper = PredictHelper(demo_nusc)
    tokens = get_prediction_challenge_split("mini_train", dataroot=str(demo_root))[::5]
    predictions = _predictions(helper, tokens)
    light = LightOffRoadRate(helper, [RowMean()])
    stock = OffRoadRate(helper, [RowMean()])  # about 3 GB: all four full maps
    light_scores = np.array([light(None, p)[0] for p in predictions])
    stock_scores = np.array([stock(None, p)[0] for p in predictions])
    np.testing.assert_array_equal(light_scores, stock_scores)
    assert 0.0 < light_scores.mean() < 1.0  # some modes on the road, some off it
    assert light_scores[-1] == 1.0 and light_scores[-2] == 1.0
    light_pixels = sum(m.size for m in light.drivable_area_polygons.values())
    stock_pixels = sum(m.size for m in stock.drivable_area_polygons.values())
    assert light_pixels * 20 < stock_pixels


def test_recorded_futures_stay_on_the_road(demo_root, demo_nusc):
    helper = PredictHelper(demo_nusc)
    metric = LightOffRoadRate(helper, [RowMean()])
    tokens = get_prediction_challenge_split("mini_train", dataroot=str(demo_root))
    off = []
    for token in tokens:
        instance, sample = token.split("_")
        future = helper.get_future_for_agent(instance, sample, 6, in_agent_frame=False)
        off.append(metric(None, Prediction(instance, sample, future[None], np.ones(1)))[0])
    assert np.mean(off) < 0.02


def test_light_config_has_the_stock_metric_names(demo_nusc):
    config = light_prediction_config(PredictHelper(demo_nusc))
    assert [m.name for m in config.metrics] == ["MinFDEK", "MinADEK", "MissRateTopK_2", "OffRoadRate"]
    assert isinstance(config.metrics[-1], LightOffRoadRate) and config.seconds == 6


def test_the_cached_raster_is_the_rasterised_one_and_follows_the_map_file(demo_root, tmp_path, monkeypatch):
    """The raster comes back from the cache equal to a fresh rasterisation; a map file changed since is
    rasterised again under another key (keyed by content, so a copy of the map shares it); an unreadable
    cache file is rebuilt, not an error."""
    from xhgp.metrics.offroad import _rasterise, drivable_mask, raster_path

    monkeypatch.setenv("XHGP_CACHE", str(tmp_path / "cache"))
    root = tmp_path / "dataroot"
    (root / "maps" / "expansion").mkdir(parents=True)
    source = demo_root / "maps" / "expansion" / "singapore-onenorth.json"
    copy = root / "maps" / "expansion" / source.name
    copy.write_bytes(source.read_bytes())
    fresh = _rasterise(str(root), "singapore-onenorth")
    assert fresh.any() and not fresh.all()

    first = drivable_mask(str(root), "singapore-onenorth")
    cached = raster_path(str(root), "singapore-onenorth")
    assert cached.is_file() and cached.stat().st_size * 4 < fresh.nbytes  # bit-packed
    again = drivable_mask(str(root), "singapore-onenorth")
    assert first.dtype == again.dtype == fresh.dtype
    assert np.array_equal(first, fresh) and np.array_equal(again, fresh)

    assert raster_path(str(demo_root), "singapore-onenorth") == cached  # the same map elsewhere
    edited = json.loads(copy.read_text())
    edited["version"] = f"{edited.get('version', '')}-edited"
    copy.write_text(json.dumps(edited))
    assert raster_path(str(root), "singapore-onenorth") != cached
    assert np.array_equal(drivable_mask(str(root), "singapore-onenorth"), fresh)

    rebuilt = raster_path(str(root), "singapore-onenorth")
    rebuilt.write_bytes(b"not a raster")
    assert np.array_equal(drivable_mask(str(root), "singapore-onenorth"), fresh)
    with np.load(rebuilt, allow_pickle=False) as f:
        assert tuple(f["shape"]) == fresh.shape
