"""Drawing a nuScenes map patch with matplotlib, from the devkit's `NuScenesMap` records.

The devkit's own polygon rendering crashes under Shapely 2 (descartes, devkit issue #1180), so polygons are
drawn here as matplotlib patches. Works on real nuScenes maps and on the synthetic town alike.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import PathPatch
from matplotlib.path import Path as MplPath
from nuscenes.map_expansion.map_api import NuScenesMap
from shapely.geometry import MultiPolygon, Polygon

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

LAYER_STYLE = {  # layer: (face colour, edge colour, z-order)
    "drivable_area": ("#d9d9d9", "none", 0),
    "walkway": ("#c7dfc4", "none", 1),
    "ped_crossing": ("#f5d78e", "#b8962e", 2),
    "stop_line": ("#e06666", "none", 3),
}


def _polygon_path(poly: Polygon) -> MplPath:
    verts, codes = [], []
    for ring in (poly.exterior, *poly.interiors):
        xy = np.asarray(ring.coords)
        verts.append(xy)
        codes += [MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY]
    return MplPath(np.concatenate(verts), codes)


def draw_polygon(
    ax: Axes, geom: BaseGeometry, face: str, edge: str = "none", z: int = 0, alpha: float = 1.0
) -> None:
    parts = geom.geoms if isinstance(geom, MultiPolygon) else [geom]
    for poly in parts:
        if isinstance(poly, Polygon) and not poly.is_empty:
            ax.add_patch(
                PathPatch(_polygon_path(poly), facecolor=face, edgecolor=edge, lw=0.6, zorder=z, alpha=alpha)
            )


def draw_map_patch(
    ax: Axes, nusc_map: NuScenesMap, box: tuple[float, float, float, float], arrows: bool = True
) -> None:
    """Draw the map inside `box` = (x_min, y_min, x_max, y_max), global metres: areas, crossings, lanes."""
    records = nusc_map.get_records_in_patch(box, [*LAYER_STYLE, "lane", "lane_connector"], mode="intersect")
    for layer, (face, edge, z) in LAYER_STYLE.items():
        for token in records.get(layer, []):
            rec = nusc_map.get(layer, token)
            tokens = rec["polygon_tokens"] if "polygon_tokens" in rec else [rec["polygon_token"]]
            for ptok in tokens:
                draw_polygon(ax, nusc_map.extract_polygon(ptok), face, edge, z)
    lane_tokens = records.get("lane", []) + records.get("lane_connector", [])
    for poses in nusc_map.discretize_lanes(lane_tokens, 1.0).values():
        xy = np.asarray(poses)[:, :2]
        if len(xy) < 2:
            continue
        ax.plot(xy[:, 0], xy[:, 1], color="#7f7f7f", lw=0.6, zorder=4)
        if arrows and len(xy) > 6:
            mid = len(xy) // 2
            d = xy[mid + 1] - xy[mid]
            ax.annotate(
                "",
                xy=xy[mid] + d,
                xytext=xy[mid],
                arrowprops={"arrowstyle": "-|>", "color": "#7f7f7f", "lw": 0.6},
                zorder=4,
            )
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])
    ax.set_aspect("equal")
