"""SUMO network -> nuScenes map expansion 1.3 (the town's map, in the `singapore-onenorth` canvas).

SUMO normal lanes become `lane` records and junction-internal lanes `lane_connector` records, each with an
`arcline_path_3` centreline and a `connectivity` entry. Around them: `drivable_area` (roads and junctions
less their walking areas), `road_segment` (one per road, one per junction with `is_intersection`),
`road_block` (one per direction), `ped_crossing`, `walkway`, `stop_line` (typed by the junction's control),
`traffic_light`, `lane_divider` and `road_divider`.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from shapely import ops
from shapely.geometry import LineString, Point, Polygon

from xhgp.synth import town
from xhgp.synth.layout import TownLayout
from xhgp.synth.map_records import MapRecords, arcline_paths
from xhgp.synth.sumo_tools import require_sumolib
from xhgp.synth.tokens import make_token

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry
    from sumolib.net import Net
    from sumolib.net.edge import Edge
    from sumolib.net.lane import Lane

VEHICLE_CLASSES = ("passenger", "truck", "bus", "motorcycle", "bicycle")
STOP_LINE_DEPTH_M = 2.0  # deep enough that lane poses 1 m apart always land in one


def _is_vehicular(lane: Lane) -> bool:
    return any(lane.allows(c) for c in VEHICLE_CLASSES)


def _lane_polygon(lane: Lane) -> Polygon:
    line = LineString(lane.getShape())
    return line.buffer(lane.getWidth() / 2.0, cap_style="flat", join_style="mitre", mitre_limit=3.0)


def _walkingarea_polygon(lane: Lane) -> Polygon:
    shape = Polygon(lane.getShape())
    return shape if shape.is_valid else shape.buffer(0)


def _end_strip(lane: Lane, depth: float, offset_from_end: float = 0.0) -> Polygon:
    """A rectangle across the lane, `depth` long, ending `offset_from_end` before the lane's end."""
    line = LineString(lane.getShape())
    end = max(line.length - offset_from_end, 0.0)
    piece = ops.substring(line, max(end - depth, 0.0), end)
    return piece.buffer(lane.getWidth() / 2.0, cap_style="flat")


def _road_key(edge_id: str, edge_ends: dict[str, tuple[str, str]]) -> str:
    """Undirected road name of a normal edge (split pieces `B0B1.-40` belong to road `B0-B1`)."""
    base = edge_id.split(".")[0]
    if base in edge_ends:
        a, b = sorted(edge_ends[base])
        return f"{a}-{b}"
    return base  # ring edges of the roundabout are one-way roads of their own


def _sorted_edges(net: Net, function: str) -> list[Edge]:
    return sorted((e for e in net.getEdges() if e.getFunction() == function), key=lambda e: e.getID())


@dataclass(frozen=True)
class _Lanes:
    """The network's vehicular lanes (edges and junction-internal connectors), their tokens and polygons."""

    vehicular: list
    token: dict[str, str]  # SUMO lane id -> lane (or lane_connector) token
    polygon: dict[str, Polygon]


@dataclass(frozen=True)
class _Crossings:
    token: dict[str, str]  # crossing edge id -> ped_crossing token
    polygon: dict[str, Polygon]
    over_edge: dict[str, list[str]]  # crossed edge id -> the crossings over it


def export_map(net_path: Path, layout: TownLayout = town.TOWN_LAYOUT) -> dict:
    """Read the SUMO network built from `layout` and return the expansion JSON dict of the town's map."""
    sumolib = require_sumolib()
    net = sumolib.net.readNet(str(net_path), withInternal=True, withPedestrianConnections=True)
    rec = MapRecords(town.CANVAS_M)
    normal_edges = _sorted_edges(net, "")
    lanes = _export_lanes(rec, normal_edges, _sorted_edges(net, "internal"))
    walking_area = _export_walkways(rec, net, normal_edges)
    crossings = _crossings(net)
    edge_ends = layout.edge_ends()
    segment_of_road, segment_of_junction = _export_road_segments(
        rec, net, normal_edges, lanes, walking_area, layout.junction_names(), edge_ends
    )
    for edge_id, tok in sorted(crossings.token.items()):
        node_id = edge_id[1:].split("_")[0]
        for poly_tok in rec.polygons(f"ped_crossing/{edge_id}", crossings.polygon[edge_id])[:1]:
            rec.add(
                "ped_crossing",
                {
                    "token": tok,
                    "polygon_token": poly_tok,
                    "road_segment_token": segment_of_junction.get(node_id, ""),
                },
            )
    block_of_edge = _export_road_blocks(rec, normal_edges, lanes, segment_of_road, edge_ends)
    for lane in lanes.vehicular:
        if lane.getEdge().getFunction() == "internal":
            rec.add(
                "lane_connector",
                {
                    "token": lanes.token[lane.getID()],
                    "polygon_token": rec.polygon(f"connector/{lane.getID()}", lanes.polygon[lane.getID()]),
                },
            )
    _add_stop_lines_and_lights(
        rec,
        net,
        normal_edges,
        lanes.token,
        block_of_edge,
        crossings.token,
        crossings.polygon,
        crossings.over_edge,
    )
    return rec.to_json()


def _export_lanes(rec: MapRecords, normal_edges: list, internal_edges: list) -> _Lanes:
    """Centrelines (arcline paths) and connectivity of every vehicular lane."""
    vehicular = [
        lane for e in (*normal_edges, *internal_edges) for lane in e.getLanes() if _is_vehicular(lane)
    ]
    lanes = _Lanes(
        vehicular,
        {lane.getID(): make_token("lane", lane.getID()) for lane in vehicular},
        {lane.getID(): _lane_polygon(lane) for lane in vehicular},
    )
    outgoing: dict[str, list[str]] = {t: [] for t in lanes.token.values()}
    incoming: dict[str, list[str]] = {t: [] for t in lanes.token.values()}
    for lane in vehicular:
        src = lanes.token[lane.getID()]
        for conn in lane.getOutgoing():
            nxt = conn.getViaLaneID() or conn.getToLane().getID()
            dst = lanes.token.get(nxt)
            if dst is not None and dst not in outgoing[src]:
                outgoing[src].append(dst)
                incoming[dst].append(src)
    for lane in vehicular:
        tok = lanes.token[lane.getID()]
        rec.data["arcline_path_3"][tok] = arcline_paths(lane.getShape())
        rec.data["connectivity"][tok] = {"incoming": incoming[tok], "outgoing": outgoing[tok]}
    return lanes


def _export_walkways(rec: MapRecords, net: Net, normal_edges: list[Edge]) -> BaseGeometry:
    """Walking areas and sidewalks as walkways; returns the walking areas' union."""
    walking_polys: list[Polygon] = []
    for edge in _sorted_edges(net, "walkingarea"):
        poly = _walkingarea_polygon(edge.getLanes()[0])
        walking_polys.append(poly)
        for tok in rec.polygons(f"walkingarea/{edge.getID()}", poly):
            rec.add("walkway", {"token": make_token("walkway", edge.getID(), tok), "polygon_token": tok})
    for edge in normal_edges:
        for lane in edge.getLanes():
            if not _is_vehicular(lane) and lane.allows("pedestrian"):
                tok = rec.polygon(f"sidewalk/{lane.getID()}", _lane_polygon(lane))
                rec.add("walkway", {"token": make_token("walkway", lane.getID()), "polygon_token": tok})
    return ops.unary_union(walking_polys)


def _crossings(net: Net) -> _Crossings:
    crossings = _Crossings({}, {}, defaultdict(list))
    for edge in _sorted_edges(net, "crossing"):
        crossings.polygon[edge.getID()] = _lane_polygon(edge.getLanes()[0])
        crossings.token[edge.getID()] = make_token("ped_crossing", edge.getID())
        for crossed in edge.getCrossingEdges():
            crossings.over_edge[crossed.getID()].append(edge.getID())
    return crossings


def _export_road_segments(
    rec: MapRecords,
    net: Net,
    normal_edges: list[Edge],
    lanes: _Lanes,
    walking_area: BaseGeometry,
    named: set,
    edge_ends: dict,
) -> tuple[dict[str, str], dict[str, str]]:
    """The drivable area and the road segments (roads, and named junctions as intersections); returns
    (road key -> its first segment token, junction id -> its first segment token)."""
    junction_area: dict[str, Polygon] = {}
    for node in sorted(net.getNodes(), key=lambda n: n.getID()):
        shape = node.getShape()
        if len(shape) >= 3:
            junction_area[node.getID()] = Polygon(shape).buffer(0).difference(walking_area)
    # A small closing (grow then shrink by 2 cm) fuses lanes that touch along their edges.
    road_area = ops.unary_union([*lanes.polygon.values(), *junction_area.values()]).buffer(0.02).buffer(-0.02)
    drivable_tokens = rec.polygons("drivable_area", road_area)
    drivable_token = make_token("drivable_area", "town")
    rec.add("drivable_area", {"token": drivable_token, "polygon_tokens": drivable_tokens})

    road_parts: dict[str, list[Polygon]] = defaultdict(list)
    for edge in normal_edges:
        polys = [lanes.polygon[lane.getID()] for lane in edge.getLanes() if lane.getID() in lanes.polygon]
        if polys:
            road_parts[_road_key(edge.getID(), edge_ends)].append(ops.unary_union(polys))
    for node_id, area in junction_area.items():
        if node_id not in named:  # lane-count split points belong to their road
            road_parts[_road_key(node_id, edge_ends)].append(area)
    segment_of_road: dict[str, str] = {}
    for road, parts in sorted(road_parts.items()):
        geom = ops.unary_union(parts)
        for i, tok in enumerate(rec.polygons(f"road_segment/{road}", geom)):
            seg = make_token("road_segment", road, i)
            segment_of_road.setdefault(road, seg)
            rec.add("road_segment", _segment(seg, tok, False, drivable_token))
    segment_of_junction: dict[str, str] = {}
    for node_id, area in junction_area.items():
        if node_id in named and not area.is_empty:
            for i, tok in enumerate(rec.polygons(f"junction/{node_id}", area)):
                seg = make_token("road_segment", "junction", node_id, i)
                segment_of_junction.setdefault(node_id, seg)
                rec.add("road_segment", _segment(seg, tok, True, drivable_token))
    return segment_of_road, segment_of_junction


def _segment(token: str, polygon_token: str, intersection: bool, drivable_token: str) -> dict:
    return {
        "token": token,
        "polygon_token": polygon_token,
        "is_intersection": intersection,
        "drivable_area_token": drivable_token,
    }


def _export_road_blocks(
    rec: MapRecords, normal_edges: list, lanes: _Lanes, segment_of_road: dict[str, str], edge_ends: dict
) -> dict[str, str]:
    """A road block per edge with its lanes and dividers; returns edge id -> road block token."""
    block_of_edge: dict[str, str] = {}
    for edge in normal_edges:
        mine = [lane for lane in edge.getLanes() if lane.getID() in lanes.polygon]
        if not mine:
            continue
        geom = ops.unary_union([lanes.polygon[lane.getID()] for lane in mine])
        shape = LineString(mine[0].getShape())
        width = sum(lane.getWidth() for lane in mine)
        start_line = _across(shape, 0.0, width, mine[0].getWidth())
        end_line = _across(shape, shape.length, width, mine[0].getWidth())
        from_tok = rec.line(f"edge_start/{edge.getID()}", start_line)
        to_tok = rec.line(f"edge_end/{edge.getID()}", end_line)
        block = make_token("road_block", edge.getID())
        block_of_edge[edge.getID()] = block
        poly_tok = rec.polygons(f"road_block/{edge.getID()}", geom)[0]
        segment = segment_of_road.get(_road_key(edge.getID(), edge_ends), "")
        rec.add(
            "road_block",
            {
                "token": block,
                "polygon_token": poly_tok,
                "from_edge_line_token": from_tok,
                "to_edge_line_token": to_tok,
                "road_segment_token": segment,
            },
        )
        _add_lanes_and_dividers(rec, edge, mine, lanes.token, lanes.polygon, from_tok, to_tok)
        ends = edge_ends.get(edge.getID().split(".")[0])
        if ends is not None and ends[0] < ends[1]:  # one divider per two-way road, drawn along a -> b
            left = LineString(mine[-1].getShape()).offset_curve(mine[-1].getWidth() / 2.0)
            rec.add(
                "road_divider",
                {
                    "token": make_token("road_divider", edge.getID()),
                    "line_token": rec.line(f"road_divider/{edge.getID()}", left),
                    "road_segment_token": segment,
                },
            )
    return block_of_edge


def _across(shape: LineString, at: float, width: float, first_width: float) -> LineString:
    """A line across a road block at distance `at` along its rightmost lane, spanning `width` metres."""
    p = shape.interpolate(at)
    q = shape.interpolate(min(at + 0.5, shape.length) if at < shape.length else max(at - 0.5, 0.0))
    dx, dy = (q.x - p.x, q.y - p.y) if at < shape.length else (p.x - q.x, p.y - q.y)
    norm = max((dx * dx + dy * dy) ** 0.5, 1e-9)
    lx, ly = -dy / norm, dx / norm  # unit vector to the left of travel
    right = first_width / 2.0
    return LineString(
        [(p.x - lx * right, p.y - ly * right), (p.x + lx * (width - right), p.y + ly * (width - right))]
    )


def _add_lanes_and_dividers(
    rec: MapRecords,
    edge: Edge,
    lanes: list[Lane],
    lane_token: dict[str, str],
    lane_poly: dict[str, Polygon],
    from_tok: str,
    to_tok: str,
) -> None:
    divider_nodes: list[list[dict]] = []
    for left_lane in lanes[1:]:
        right_lane_shape = LineString(lanes[lanes.index(left_lane) - 1].getShape())
        line = right_lane_shape.offset_curve(lanes[0].getWidth() / 2.0)
        segs = [{"node_token": rec.node(x, y), "segment_type": "DOUBLE_DASHED_WHITE"} for x, y in line.coords]
        divider_nodes.append(segs)
        rec.add(
            "lane_divider",
            {
                "token": make_token("lane_divider", left_lane.getID()),
                "line_token": rec.line(f"lane_divider/{left_lane.getID()}", line),
                "lane_divider_segments": segs,
            },
        )
    for i, lane in enumerate(lanes):
        rec.add(
            "lane",
            {
                "token": lane_token[lane.getID()],
                "polygon_token": rec.polygon(f"lane/{lane.getID()}", lane_poly[lane.getID()]),
                "lane_type": "CAR",
                "from_edge_line_token": from_tok,
                "to_edge_line_token": to_tok,
                "left_lane_divider_segments": divider_nodes[i] if i < len(divider_nodes) else [],
                "right_lane_divider_segments": divider_nodes[i - 1] if i > 0 else [],
            },
        )


def _add_stop_lines_and_lights(
    rec: MapRecords,
    net: Net,
    normal_edges: list[Edge],
    lane_token: dict[str, str],
    block_of_edge: dict[str, str],
    crossing_token: dict[str, str],
    crossing_poly: dict[str, Polygon],
    crossings_over_edge: dict[str, list[str]],
) -> None:
    """Stop lines at lane ends, typed by the junction's control; TURN_STOP on signalled right turns."""
    for edge in normal_edges:
        node = edge.getToNode()
        lanes = [lane for lane in edge.getLanes() if lane.getID() in lane_token]
        if not lanes or node.getType() == "dead_end" or "." in node.getID():
            continue
        signalled = node.getType() == "traffic_light"
        light_token = _add_traffic_light(rec, edge, lanes, block_of_edge) if signalled else ""
        own_crossings = [
            c for c in crossings_over_edge.get(edge.getID(), []) if c[1:].split("_")[0] == node.getID()
        ]
        for lane in lanes:
            states = {
                conn.getState() for conn in lane.getOutgoing() if conn.getToLane().getID() in lane_token
            }
            kind = _stop_line_kind(node.getType(), states, bool(own_crossings)) if states else None
            if kind is None:
                continue
            tok = rec.polygon(f"stop_line/{lane.getID()}", _end_strip(lane, STOP_LINE_DEPTH_M))
            rec.add(
                "stop_line",
                {
                    "token": make_token("stop_line", lane.getID()),
                    "polygon_token": tok,
                    "stop_line_type": kind,
                    "ped_crossing_tokens": [crossing_token[c] for c in own_crossings]
                    if kind == "PED_CROSSING"
                    else [],
                    "traffic_light_tokens": [light_token] if kind == "TRAFFIC_LIGHT" else [],
                    "road_block_token": block_of_edge.get(edge.getID(), ""),
                },
            )
            if signalled:
                _add_turn_stops(
                    rec, net, lane, lane_token, crossing_token, crossing_poly, crossings_over_edge
                )


def _stop_line_kind(node_type: str, states: set[str], crossed: bool) -> str | None:
    """The stop line at a lane's end from the junction's control and the lane's link states (None: none)."""
    if node_type == "traffic_light":
        return "TRAFFIC_LIGHT"
    if node_type == "allway_stop" or "s" in states or "w" in states:
        return "STOP_SIGN"
    if states & {"m", "="}:
        return "YIELD"
    return "PED_CROSSING" if crossed else None


def _add_traffic_light(rec: MapRecords, edge: Edge, lanes: list[Lane], block_of_edge: dict[str, str]) -> str:
    """A traffic light across the end of `edge`; returns its token."""
    width = sum(lane.getWidth() for lane in lanes)
    shape = LineString(lanes[0].getShape())
    light_token = make_token("traffic_light", edge.getID())
    end = shape.interpolate(shape.length)
    rec.add(
        "traffic_light",
        {
            "token": light_token,
            "line_token": rec.line(
                f"traffic_light/{edge.getID()}",
                _across(shape, shape.length, width, lanes[0].getWidth()),
            ),
            "traffic_light_type": "VERTICAL",
            "from_road_block_token": block_of_edge.get(edge.getID(), ""),
            "items": [
                {
                    "color": c,
                    "shape": "CIRCLE",
                    "rel_pos": {"tx": 0.0, "ty": 0.0, "tz": 0.3 * k, "rx": 0.0, "ry": 0.0, "rz": 0.0},
                    "to_road_block_tokens": [],
                }
                for k, c in enumerate(("GREEN", "YELLOW", "RED"))
            ],
            "pose": {
                "tx": round(end.x, 3),
                "ty": round(end.y, 3),
                "tz": 3.0,
                "rx": 0.0,
                "ry": 0.0,
                "rz": 0.0,
            },
        },
    )
    return light_token


def _add_turn_stops(
    rec: MapRecords,
    net: Net,
    lane: Lane,
    lane_token: dict[str, str],
    crossing_token: dict[str, str],
    crossing_poly: dict[str, Polygon],
    crossings_over_edge: dict[str, list[str]],
) -> None:
    """TURN_STOP lines where a signalled right turn from `lane` meets a crossing (the first one only)."""
    for conn in lane.getOutgoing():
        via = conn.getViaLaneID()
        if conn.getDirection() != "r" or not via or via not in lane_token:
            continue
        via_lane = net.getLane(via)
        path = LineString(via_lane.getShape())
        for cid in sorted(crossings_over_edge.get(conn.getToLane().getEdge().getID(), [])):
            hit = path.intersection(crossing_poly[cid])
            if hit.is_empty:
                continue
            at = min(path.project(Point(c)) for c in _coords(hit))
            strip = ops.substring(path, max(at - STOP_LINE_DEPTH_M, 0.0), max(at, 0.05))
            rec.add(
                "stop_line",
                {
                    "token": make_token("stop_line", "turn", via),
                    "polygon_token": rec.polygon(
                        f"turn_stop/{via}", strip.buffer(via_lane.getWidth() / 2.0, cap_style="flat")
                    ),
                    "stop_line_type": "TURN_STOP",
                    "ped_crossing_tokens": [crossing_token[cid]],
                    "traffic_light_tokens": [],
                    "road_block_token": "",
                },
            )
            break


def _coords(geom: BaseGeometry) -> list[tuple[float, float]]:
    if hasattr(geom, "geoms"):
        return [c for g in geom.geoms for c in g.coords]
    return list(geom.coords)
