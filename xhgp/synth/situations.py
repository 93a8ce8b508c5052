"""Finding the paper's situations in a nuScenes-format dataset of the town, through the devkit.

Each detector looks at one prediction token (focal vehicle at a sample) and says whether the situation
holds. They choose the demo's scenes and let the tests check that the shipped demo really contains them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from nuscenes import NuScenes
from nuscenes.eval.common.utils import quaternion_yaw
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.prediction import PredictHelper
from pyquaternion import Quaternion
from shapely import ops

from xhgp.constants import wrap_angle
from xhgp.synth import town
from xhgp.synth.layout import TownLayout
from xhgp.synth.resim_bundle import read_layout

NEAR_M = 30.0


@dataclass
class DatasetView:
    """The devkit objects a detector needs, and map areas computed once."""

    nusc: NuScenes
    helper: PredictHelper
    nusc_map: NuScenesMap
    intersections: shapely.Geometry
    crossings: shapely.Geometry
    layout: TownLayout = town.TOWN_LAYOUT

    @classmethod
    def open(cls, nusc: NuScenes) -> DatasetView:
        nusc_map = NuScenesMap(nusc.dataroot, town.MAP_NAME)
        inter = [
            nusc_map.extract_polygon(r["polygon_token"])
            for r in nusc_map.road_segment
            if r["is_intersection"]
        ]
        cross = [nusc_map.extract_polygon(r["polygon_token"]) for r in nusc_map.ped_crossing]
        return cls(
            nusc,
            PredictHelper(nusc),
            nusc_map,
            ops.unary_union(inter),
            ops.unary_union(cross),
            read_layout(nusc.dataroot),
        )

    def others(self, instance: str, sample: str) -> list[dict]:
        return [a for a in self.helper.get_annotations_for_sample(sample) if a["instance_token"] != instance]


def _focal(view: DatasetView, instance: str, sample: str) -> tuple[np.ndarray, float, np.ndarray]:
    ann = view.helper.get_sample_annotation(instance, sample)
    future = view.helper.get_future_for_agent(instance, sample, 6, in_agent_frame=False)
    return np.asarray(ann["translation"][:2]), quaternion_yaw(Quaternion(ann["rotation"])), future


def bicycle_near_crossed_intersection(view: DatasetView, instance: str, sample: str) -> bool:
    """The focal car drives through an intersection while a bicycle is within 30 m of it."""
    here, _, future = _focal(view, instance, sample)
    inside = shapely.contains_xy(view.intersections, future[:, 0], future[:, 1])
    if not inside.any():
        return False
    entry = future[int(np.argmax(inside))]
    for a in view.others(instance, sample):
        if a["category_name"] == "vehicle.bicycle":
            xy = np.asarray(a["translation"][:2])
            if min(np.hypot(*(xy - entry)), np.hypot(*(xy - here))) < NEAR_M:
                return True
    return False


def in_roundabout(view: DatasetView, instance: str, sample: str) -> bool:
    """The focal vehicle is on the roundabout's ring."""
    here, _, _ = _focal(view, instance, sample)
    ring = view.layout.roundabout
    if ring is None:
        return False
    r = np.hypot(*(here - np.asarray(ring.centre)))
    return abs(r - ring.radius) < 4.0


def right_turn_at_t_junction(view: DatasetView, instance: str, sample: str) -> bool:
    """Within its 6 s future the focal vehicle turns right (about -90 deg) through a T-junction."""
    here, yaw0, future = _focal(view, instance, sample)
    records = view.helper.get_future_for_agent(instance, sample, 6, in_agent_frame=False, just_xy=False)
    yaw_end = quaternion_yaw(Quaternion(records[-1]["rotation"]))
    turn = wrap_angle(yaw_end - yaw0)
    if not -2.2 < turn < -1.0:
        return False
    path = np.concatenate([here[None], future])
    for j in view.layout.junctions:
        if j.kind == "t_junction" and np.min(np.hypot(path[:, 0] - j.x, path[:, 1] - j.y)) < 12.0:
            return True
    return False


def pedestrians_on_crosswalk(view: DatasetView, instance: str, sample: str) -> bool:
    """A pedestrian is on a crosswalk within 30 m of the focal vehicle."""
    here, _, _ = _focal(view, instance, sample)
    for a in view.others(instance, sample):
        if a["category_name"].startswith("human."):
            x, y = a["translation"][:2]
            if np.hypot(x - here[0], y - here[1]) < NEAR_M and shapely.contains_xy(view.crossings, x, y):
                return True
    return False


def stopped_vehicle_ahead(view: DatasetView, instance: str, sample: str) -> bool:
    """A vehicle stands (< 0.5 m/s) 3-25 m ahead of the focal vehicle in its lane."""
    here, yaw, _ = _focal(view, instance, sample)
    fwd = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-fwd[1], fwd[0]])
    for a in view.others(instance, sample):
        if not a["category_name"].startswith("vehicle."):
            continue
        d = np.asarray(a["translation"][:2]) - here
        if 3.0 < d @ fwd < 25.0 and abs(d @ left) < 1.8:
            v = view.helper.get_velocity_for_agent(a["instance_token"], sample)
            if not np.isnan(v) and v < 0.5:
                return True
    return False


SITUATIONS: dict[str, Callable[[DatasetView, str, str], bool]] = {
    "bicycle_near_crossed_intersection": bicycle_near_crossed_intersection,
    "vehicle_in_roundabout": in_roundabout,
    "right_turn_at_t_junction": right_turn_at_t_junction,
    "pedestrians_on_crosswalk": pedestrians_on_crosswalk,
    "stopped_vehicle_ahead": stopped_vehicle_ahead,
}


def find_situations(view: DatasetView, tokens: list[str]) -> dict[str, list[str]]:
    """{situation: [prediction tokens where it holds]} over `tokens` (`instance_sample`)."""
    out: dict[str, list[str]] = {name: [] for name in SITUATIONS}
    for token in tokens:
        instance, sample = token.split("_")
        for name, detect in SITUATIONS.items():
            if detect(view, instance, sample):
                out[name].append(token)
    return out
