"""A memory-light `OffRoadRate` that gives the devkit's numbers.

The stock metric rasterises the drivable area of all four nuScenes maps over their full canvases at 10 px/m
(about 3 GB, even for maps a dataset never uses). This subclass rasterises only the maps named by the
dataset's logs, and only the rectangle from the map origin to the far corner of the drivable area (plus a
margin). The raster keeps the stock origin and scale, so every pixel index is the same; a point beyond the
smaller raster is out of bounds, which the stock metric also counts as off-road (it lies on a 0 pixel or
off the canvas there). Scoring (`__call__`) is inherited unchanged.

Rasterising a town map takes a good part of a second, paid by every process that scores a prediction, so
each raster is kept in the user cache (`rasters/` under `$XHGP_CACHE` or `~/.cache/xhgp`), bit-packed,
keyed by the map file's content (SHA-256) and `RASTER_VERSION`: a changed map is rasterised again, the
same map in another dataroot shares its raster, and an unreadable cache file is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from nuscenes.eval.prediction import config as devkit_config
from nuscenes.eval.prediction.config import PredictionConfig
from nuscenes.eval.prediction.metrics import (
    Aggregator,
    MinADEK,
    MinFDEK,
    OffRoadRate,
    deserialize_aggregator,
    deserialize_metric,
)
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.prediction import PredictHelper

from xhgp.atomic_files import temporary_path
from xhgp.data.demo import cache_root, file_digest

MARGIN_M = 1.0
RASTER_VERSION = 1  # raise when the raster's extent, scale or values change


class LightOffRoadRate(OffRoadRate):
    """`OffRoadRate` with rasters of the used maps only, cropped to their drivable area's extent."""

    @staticmethod
    def load_drivable_area_masks(helper: PredictHelper) -> dict[str, np.ndarray]:
        used = sorted({log["location"] for log in helper.data.log})
        return {map_name: drivable_mask(helper.data.dataroot, map_name) for map_name in used}


def drivable_mask(dataroot: str, map_name: str) -> np.ndarray:
    """[H, W] uint8 drivable area (1) at 10 px/m from the map origin, from the cache when it has this map."""
    cached = raster_path(dataroot, map_name)
    if cached is not None:
        try:
            with np.load(cached, allow_pickle=False) as f:
                return np.unpackbits(f["bits"], count=int(np.prod(f["shape"]))).reshape(f["shape"])
        except (OSError, ValueError, KeyError, EOFError):
            pass  # absent or unreadable: rasterise and write it again
    mask = _rasterise(dataroot, map_name)
    if cached is not None and np.array_equal(mask, mask.astype(bool)):
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = temporary_path(cached)
        with open(tmp, "wb") as f:
            np.savez(f, bits=np.packbits(mask), shape=np.array(mask.shape))
        os.replace(tmp, cached)
    return mask


def raster_path(dataroot: str, map_name: str) -> Path | None:
    """Where the cache keeps this map's raster (None: the map file is not there to key it on)."""
    try:
        content = file_digest(Path(dataroot, "maps", "expansion", f"{map_name}.json"))
    except OSError:
        return None
    key = f"{content}|{MARGIN_M}|{RASTER_VERSION}"
    return cache_root() / "rasters" / f"{map_name}-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"


def _rasterise(dataroot: str, map_name: str) -> np.ndarray:
    nusc_map = NuScenesMap(dataroot, map_name=map_name)
    polygons = [nusc_map.extract_polygon(t) for rec in nusc_map.drivable_area for t in rec["polygon_tokens"]]
    if not polygons:
        return np.zeros((1, 1), dtype=np.uint8)  # everything off-road, as in the stock mask
    max_x = max(p.bounds[2] for p in polygons)
    max_y = max(p.bounds[3] for p in polygons)
    width = float(math.ceil(max_x + MARGIN_M))  # whole metres keep the scale at exactly 10 px/m
    height = float(math.ceil(max_y + MARGIN_M))
    patch = (width / 2.0, height / 2.0, height, width)
    return nusc_map.get_map_mask(patch, 0, ["drivable_area"], canvas_size=None)[0]


def light_prediction_config(
    helper: PredictHelper,
    config_name: str = "predict_2020_icra.json",
    displacement_aggregators: Sequence[Aggregator] = (),
) -> PredictionConfig:
    """The devkit's named prediction config with `OffRoadRate` replaced by `LightOffRoadRate`, and
    `displacement_aggregators` added to the config's own on `MinADEK` and `MinFDEK`
    (`xhgp.metrics.robust_aggregators`).

    Built without ever constructing the stock `OffRoadRate` (whose constructor allocates the 3 GB).
    """
    path = os.path.join(os.path.dirname(devkit_config.__file__), "configs", config_name)
    with open(path) as f:
        content = json.load(f)
    metrics = []
    for cfg in content["metrics"]:
        if cfg["name"] == "OffRoadRate":
            metrics.append(LightOffRoadRate(helper, [deserialize_aggregator(a) for a in cfg["aggregators"]]))
        else:
            metric = deserialize_metric(cfg, helper)
            if isinstance(metric, MinADEK | MinFDEK) and displacement_aggregators:
                metric = type(metric)(cfg["k_to_report"], [*metric.aggregators, *displacement_aggregators])
            metrics.append(metric)
    return PredictionConfig(metrics, seconds=content["seconds"])
