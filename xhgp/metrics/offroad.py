"""A memory-light `OffRoadRate` that gives the devkit's numbers.

The stock metric rasterises the drivable area of all four nuScenes maps over their full canvases at 10 px/m
(about 3 GB, even for maps a dataset never uses). This subclass rasterises only the maps named by the
dataset's logs, and only the rectangle from the map origin to the far corner of the drivable area (plus a
margin). The raster keeps the stock origin and scale, so every pixel index is the same; a point beyond the
smaller raster is out of bounds, which the stock metric also counts as off-road (it lies on a 0 pixel or
off the canvas there). Scoring (`__call__`) is inherited unchanged.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
from nuscenes.eval.prediction import config as devkit_config
from nuscenes.eval.prediction.config import PredictionConfig
from nuscenes.eval.prediction.metrics import OffRoadRate, deserialize_aggregator, deserialize_metric
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.prediction import PredictHelper

MARGIN_M = 1.0


class LightOffRoadRate(OffRoadRate):
    """`OffRoadRate` with rasters of the used maps only, cropped to their drivable area's extent."""

    @staticmethod
    def load_drivable_area_masks(helper: PredictHelper) -> dict[str, np.ndarray]:
        used = sorted({log["location"] for log in helper.data.log})
        masks = {}
        for map_name in used:
            nusc_map = NuScenesMap(helper.data.dataroot, map_name=map_name)
            polygons = [
                nusc_map.extract_polygon(t) for rec in nusc_map.drivable_area for t in rec["polygon_tokens"]
            ]
            if not polygons:
                masks[map_name] = np.zeros(
                    (1, 1), dtype=np.uint8
                )  # everything off-road, as in the stock mask
                continue
            max_x = max(p.bounds[2] for p in polygons)
            max_y = max(p.bounds[3] for p in polygons)
            width = float(math.ceil(max_x + MARGIN_M))  # whole metres keep the scale at exactly 10 px/m
            height = float(math.ceil(max_y + MARGIN_M))
            patch = (width / 2.0, height / 2.0, height, width)
            masks[map_name] = nusc_map.get_map_mask(patch, 0, ["drivable_area"], canvas_size=None)[0]
        return masks


def light_prediction_config(
    helper: PredictHelper, config_name: str = "predict_2020_icra.json"
) -> PredictionConfig:
    """The devkit's named prediction config with `OffRoadRate` replaced by `LightOffRoadRate`.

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
            metrics.append(deserialize_metric(cfg, helper))
    return PredictionConfig(metrics, seconds=content["seconds"])
