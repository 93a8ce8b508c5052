"""Building the records of a nuScenes map-expansion 1.3 file: shared nodes, lines, polygons, arclines.

Touching polygons and lines share node tokens (a node is identified by its position to the millimetre), as in
the real maps, where `get_next_roads` compares node tokens.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from xhgp.synth.tokens import make_token

POLYGON_LAYERS = (
    "drivable_area",
    "road_segment",
    "road_block",
    "lane",
    "ped_crossing",
    "walkway",
    "stop_line",
    "carpark_area",
    "road_divider",
    "lane_divider",
    "traffic_light",
    "lane_connector",
)
MIN_HOLE_AREA_M2 = 1.0
STRAIGHT_RADIUS_M = 999.999  # the devkit's own convention for a straight arcline path


def empty_map(canvas_edge: Sequence[float]) -> dict:
    """An expansion file with every required key and no records (the devkit wants all four maps)."""
    out: dict = {"version": "1.3", "canvas_edge": [float(canvas_edge[0]), float(canvas_edge[1])]}
    for key in ("polygon", "line", "node", *POLYGON_LAYERS):
        out[key] = []
    out["arcline_path_3"] = {}
    out["connectivity"] = {}
    return out


def arcline_paths(points: Sequence[tuple[float, float]]) -> list[dict]:
    """A polyline as a chain of straight arcline paths (`LSR`, radius 999.999, lengths [0, L, 0])."""
    paths = []
    for (x0, y0), (x1, y1) in itertools.pairwise(points):
        length = math.hypot(x1 - x0, y1 - y0)
        if length < 1e-3:
            continue
        yaw = math.atan2(y1 - y0, x1 - x0)
        paths.append(
            {
                "start_pose": [round(x0, 4), round(y0, 4), round(yaw, 6)],
                "end_pose": [round(x1, 4), round(y1, 4), round(yaw, 6)],
                "shape": "LSR",
                "radius": STRAIGHT_RADIUS_M,
                "segment_length": [0.0, round(length, 4), 0.0],
            }
        )
    return paths


class MapRecords:
    """Accumulates the records of one map; `to_json()` gives the expansion file's dict."""

    def __init__(self, canvas_edge: Sequence[float]) -> None:
        self.data = empty_map(canvas_edge)
        self._node_by_position: dict[tuple[int, int], str] = {}

    def node(self, x: float, y: float) -> str:
        key = (round(x * 1000), round(y * 1000))
        token = self._node_by_position.get(key)
        if token is None:
            token = make_token("node", *key)
            self._node_by_position[key] = token
            self.data["node"].append({"token": token, "x": key[0] / 1000, "y": key[1] / 1000})
        return token

    def _ring(self, coords: Iterable[tuple[float, float]]) -> list[str]:
        tokens = [self.node(x, y) for x, y in list(coords)[:-1]]  # shapely rings repeat the first point
        return [t for i, t in enumerate(tokens) if i == 0 or t != tokens[i - 1]]

    def polygon(self, name: str, geom: Polygon) -> str:
        """Add one polygon (with holes); `name` makes its token unique and stable.

        Holes smaller than `MIN_HOLE_AREA_M2` (slivers left by unions of touching shapes) are dropped.
        """
        token = make_token("polygon", name)
        geom = shapely.set_precision(geom, 0.001)  # snap to the node grid, keeping the polygon valid
        if not isinstance(geom, Polygon):
            geom = max(getattr(geom, "geoms", [geom]), key=lambda g: g.area)
        exterior = self._ring(geom.exterior.coords)
        if len(exterior) < 3:
            raise ValueError(f"polygon {name} is degenerate after snapping to millimetres")
        holes = [self._ring(h.coords) for h in geom.interiors if Polygon(h).area >= MIN_HOLE_AREA_M2]
        self.data["polygon"].append(
            {
                "token": token,
                "exterior_node_tokens": exterior,
                "holes": [{"node_tokens": h} for h in holes if len(h) >= 3],
            }
        )
        return token

    def polygons(self, name: str, geom: BaseGeometry) -> list[str]:
        parts = list(geom.geoms) if isinstance(geom, MultiPolygon) else [geom]
        parts = [p for p in parts if isinstance(p, Polygon) and not p.is_empty and p.area > 1e-4]
        return [self.polygon(f"{name}/{i}", p) for i, p in enumerate(parts)]

    def line(self, name: str, geom: LineString) -> str:
        token = make_token("line", name)
        self.data["line"].append({"token": token, "node_tokens": [self.node(x, y) for x, y in geom.coords]})
        return token

    def add(self, layer: str, record: dict) -> dict:
        self.data[layer].append(record)
        return record

    def to_json(self) -> dict:
        return self.data
