"""The areas of a map where agents can be: the drivable area for vehicles, walkways and crossings for
pedestrians, and the map's canvas. Built once per map (shapely unions, prepared), queried per point.

Used by the DSL's plausibility checks: a vehicle off the drivable area is implausible, a point far from every
area (or off the canvas) is not on the map at all.
"""

from __future__ import annotations

import numpy as np
import shapely
from nuscenes.map_expansion.map_api import NuScenesMap


def _union(polygons: list) -> shapely.Geometry | None:
    if not polygons:
        return None
    union = shapely.union_all(polygons)
    shapely.prepare(union)
    return union


class MapAreas:
    """Global-frame areas of one map."""

    def __init__(self, nusc_map: NuScenesMap) -> None:
        self.map_name = nusc_map.map_name
        drivable = [
            nusc_map.extract_polygon(t) for rec in nusc_map.drivable_area for t in rec["polygon_tokens"]
        ]
        walkable = [
            nusc_map.extract_polygon(rec["polygon_token"])
            for rec in (*nusc_map.walkway, *nusc_map.ped_crossing)
        ]
        self.drivable = _union(drivable)
        self.walkable = _union(walkable)
        self.anywhere = _union([g for g in (self.drivable, self.walkable) if g is not None])
        self.canvas = tuple(float(v) for v in nusc_map.canvas_edge)  # (width, height) metres from the origin

    def on_canvas(self, xy: np.ndarray) -> bool:
        x, y = float(xy[0]), float(xy[1])
        return bool(np.isfinite([x, y]).all()) and 0.0 <= x <= self.canvas[0] and 0.0 <= y <= self.canvas[1]

    def on_drivable(self, xy: np.ndarray) -> bool:
        return self.drivable is not None and bool(
            shapely.contains_xy(self.drivable, float(xy[0]), float(xy[1]))
        )

    def on_walkable(self, xy: np.ndarray) -> bool:
        return self.walkable is not None and bool(
            shapely.contains_xy(self.walkable, float(xy[0]), float(xy[1]))
        )

    def distance_to_map(self, xy: np.ndarray) -> float:
        """Metres from the point to the nearest drivable area, walkway or crossing (inf when the map has none)."""
        if self.anywhere is None or not self.on_canvas(xy):
            return float("inf")
        return float(self.anywhere.distance(shapely.Point(float(xy[0]), float(xy[1]))))
