"""The areas of a map where agents can be: the drivable area for vehicles, walkways and crossings for
pedestrians, and the map's canvas. Built once per map (shapely unions, prepared), queried per point.

Used by the DSL's plausibility checks: a vehicle off the drivable area is implausible, a point far from every
area (or off the canvas) is not on the map at all.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import shapely
import shapely.errors

if TYPE_CHECKING:
    from nuscenes.map_expansion.map_api import NuScenesMap


def _union(polygons: list) -> shapely.Geometry | None:
    if not polygons:
        return None
    union = shapely.union_all(polygons)
    shapely.prepare(union)
    return union


def _prepared(geometry: shapely.Geometry | None) -> shapely.Geometry | None:
    if geometry is not None:
        shapely.prepare(geometry)
    return geometry


class MapAreas:
    """Global-frame areas of one map: `drivable`, `walkable` (walkways and crossings), `anywhere` (either),
    each a prepared shapely geometry or None; `canvas` (width, height) metres from the origin."""

    def __init__(
        self,
        map_name: str,
        drivable: shapely.Geometry | None,
        walkable: shapely.Geometry | None,
        canvas: tuple[float, float],
    ) -> None:
        self.map_name = map_name
        self.drivable = _prepared(drivable)
        self.walkable = _prepared(walkable)
        self.anywhere = _union([g for g in (self.drivable, self.walkable) if g is not None])
        self.canvas = tuple(float(v) for v in canvas)

    @classmethod
    def of_map(cls, nusc_map: NuScenesMap) -> MapAreas:
        """The areas of a devkit map expansion (unions of its polygons)."""
        drivable = [
            nusc_map.extract_polygon(t) for rec in nusc_map.drivable_area for t in rec["polygon_tokens"]
        ]
        walkable = [
            nusc_map.extract_polygon(rec["polygon_token"])
            for rec in (*nusc_map.walkway, *nusc_map.ped_crossing)
        ]
        return cls(nusc_map.map_name, _union(drivable), _union(walkable), tuple(nusc_map.canvas_edge))

    def to_dict(self) -> dict:
        """JSON-ready: the geometries as hex WKB (exact), the canvas and the map's name."""

        def hex_wkb(g: shapely.Geometry | None) -> str | None:
            return None if g is None else shapely.to_wkb(g, hex=True)

        return {
            "map_name": self.map_name,
            "canvas": list(self.canvas),
            "drivable": hex_wkb(self.drivable),
            "walkable": hex_wkb(self.walkable),
        }

    @classmethod
    def from_dict(cls, data: dict) -> MapAreas:
        """The inverse of `to_dict`; a damaged geometry is a ValueError."""
        try:
            geoms = [None if data[k] is None else shapely.from_wkb(data[k]) for k in ("drivable", "walkable")]
        except shapely.errors.ShapelyError as exc:
            raise ValueError(f"unreadable map area ({exc})") from None
        return cls(str(data["map_name"]), *geoms, tuple(data["canvas"]))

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
