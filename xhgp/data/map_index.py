"""A per-map index of lane nodes, built once through the devkit and queried per sample in O(local).

The devkit's `get_records_in_radius` tests every record of a layer against the query box, a whole-map scan
per sample. Here every lane and lane connector is discretised once (`NuScenesMap.discretize_lanes`, 1 m),
split into nodes of at most 20 poses (ceil(n / 20) near-equal pieces, as the reference), its poses flagged
against stop lines and crosswalks once, and the nodes put in a shapely STRtree; a sample then only touches
the nodes near it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from nuscenes.map_expansion.map_api import NuScenesMap

from xhgp.data.scene import LANE_FLAGS, LANE_POSES

STOP_LINE_FLAG = {  # stop-line type -> the lane flag it sets (index into LANE_FLAGS)
    "STOP_SIGN": LANE_FLAGS.index("stop_line"),
    "YIELD": LANE_FLAGS.index("stop_line"),
    "TURN_STOP": LANE_FLAGS.index("turn_stop"),
    "PED_CROSSING": LANE_FLAGS.index("ped_crossing"),
    "TRAFFIC_LIGHT": LANE_FLAGS.index("traffic_light"),
}
CROSSWALK_FLAG = LANE_FLAGS.index("ped_crossing")


@dataclass(frozen=True)
class MapNode:
    """A node of the map's lane graph (global frame): a piece of one lane."""

    lane_token: str
    piece: int  # index of this piece along its lane
    poses: np.ndarray  # [n, 3] global (x, y, yaw)
    flags: np.ndarray  # [n, 4] bool


class MapIndex:
    """Lane nodes of one map with a spatial index and the lane-level successor relation."""

    def __init__(self, nusc_map: NuScenesMap, resolution_m: float = 1.0) -> None:
        self.map_name = nusc_map.map_name
        tokens = sorted(r["token"] for r in nusc_map.lane + nusc_map.lane_connector)
        lines = nusc_map.discretize_lanes(tokens, resolution_m)
        flag_areas = _flag_areas(nusc_map)
        self.nodes: list[MapNode] = []
        self.pieces_of_lane: dict[str, list[int]] = {}
        for token in tokens:
            poses = _dedupe(np.asarray(lines[token], dtype=np.float64).reshape(-1, 3))
            if len(poses) == 0:
                continue
            flags = _flags(poses, flag_areas)
            ids = []
            for k, idx in enumerate(
                np.array_split(np.arange(len(poses)), math.ceil(len(poses) / LANE_POSES))
            ):
                ids.append(len(self.nodes))
                self.nodes.append(MapNode(token, k, poses[idx], flags[idx]))
            self.pieces_of_lane[token] = ids
        self.outgoing = {t: list(nusc_map.get_outgoing_lane_ids(t)) for t in self.pieces_of_lane}
        geoms = [
            shapely.LineString(n.poses[:, :2]) if len(n.poses) > 1 else shapely.Point(n.poses[0, :2])
            for n in self.nodes
        ]
        self.tree = shapely.STRtree(geoms)

    def query(self, polygon: shapely.Geometry) -> np.ndarray:
        """Sorted ids of the nodes whose centreline touches `polygon` (global frame)."""
        return np.sort(self.tree.query(polygon, predicate="intersects"))

    def successors(self, node_id: int) -> list[int]:
        """Next piece of the same lane, else the first pieces of the lane's outgoing lanes."""
        node = self.nodes[node_id]
        pieces = self.pieces_of_lane[node.lane_token]
        if node.piece + 1 < len(pieces):
            return [pieces[node.piece + 1]]
        return [
            self.pieces_of_lane[t][0]
            for t in self.outgoing.get(node.lane_token, [])
            if t in self.pieces_of_lane
        ]


def _dedupe(poses: np.ndarray) -> np.ndarray:
    """Drop the duplicated joint poses that `discretize_lane` writes between arcline paths."""
    if len(poses) < 2:
        return poses
    keep = np.concatenate([[True], np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1) > 1e-6])
    return poses[keep]


def _flag_areas(nusc_map: NuScenesMap) -> list[shapely.Geometry | None]:
    """Per flag, the union of the areas that set it (prepared for fast point tests), or None."""
    areas: list[list[shapely.Geometry]] = [[] for _ in LANE_FLAGS]
    for rec in nusc_map.stop_line:
        k = STOP_LINE_FLAG.get(rec.get("stop_line_type", ""))
        if k is not None:
            areas[k].append(nusc_map.extract_polygon(rec["polygon_token"]))
    for rec in nusc_map.ped_crossing:
        areas[CROSSWALK_FLAG].append(nusc_map.extract_polygon(rec["polygon_token"]))
    unions = []
    for polys in areas:
        union = shapely.union_all(polys) if polys else None
        if union is not None:
            shapely.prepare(union)
        unions.append(union)
    return unions


def _flags(poses: np.ndarray, areas: list[shapely.Geometry | None]) -> np.ndarray:
    flags = np.zeros((len(poses), len(LANE_FLAGS)), dtype=bool)
    for k, union in enumerate(areas):
        if union is not None:
            flags[:, k] = shapely.contains_xy(union, poses[:, 0], poses[:, 1])
    return flags
