"""The synthetic town's road network: a fixed layout built into a SUMO network with netconvert.

Layout (SUMO metres before the offset; north is +y):

    A0 --- A1(tls,T) --- A2(T) --- A3                    N
    |        |            |         |                    |
    B0(T) == B1(tls) ==== B2(stop) = B3(tls) ====== (roundabout) --- E
    |        |            |         |                    |
    C0 --- C1(T) ------- C2(T) --- C3                    S

`==` is a two-lane avenue with a left-turn lane before the signals; the rest are one lane per direction.
netconvert adds sidewalks, crosswalks at every junction, walking areas and the roundabout's right of way.
The whole town is shifted by `ORIGIN` so that it lies inside the `singapore-onenorth` canvas, the map name
that the devkit insists on (see `reference/nuscenes-format.md`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from xhgp.synth.sumo_tools import run_sumo_tool

MAP_NAME = "singapore-onenorth"
CANVAS_M = (1585.6, 2025.0)  # the devkit's hard-coded onenorth canvas, width x height
ORIGIN = (400.0, 900.0)  # where the layout's (0, 0) lands in the map frame, metres
LANE_WIDTH_M = 3.2
SPACING_M = 150.0
TURN_LATERAL_ACCEL = 3.5  # m/s^2: junction speeds for comfortable turns (netconvert's default is 5.5)
CORNER_RADIUS_M = 12.0  # the grid's 90 deg bends: a street corner, not a junction's tight turn


@dataclass(frozen=True)
class Junction:
    """A named junction of the layout: `kind` is one of four_way, t_junction, corner, roundabout, dead_end."""

    name: str
    x: float  # map frame, metres
    y: float
    kind: str
    control: str  # SUMO node type: traffic_light, priority, allway_stop, right_before_left


def _grid(col: int, row: int) -> tuple[float, float]:
    return ORIGIN[0] + col * SPACING_M, ORIGIN[1] + (2 - row) * SPACING_M


ROUNDABOUT_CENTRE = (ORIGIN[0] + 600.0, ORIGIN[1] + 150.0)
ROUNDABOUT_RADIUS_M = 25.0

JUNCTIONS: tuple[Junction, ...] = (
    Junction("A0", *_grid(0, 0), "corner", "priority"),
    Junction("A1", *_grid(1, 0), "t_junction", "traffic_light"),
    Junction("A2", *_grid(2, 0), "t_junction", "priority"),
    Junction("A3", *_grid(3, 0), "corner", "priority"),
    Junction("B0", *_grid(0, 1), "t_junction", "right_before_left"),
    Junction("B1", *_grid(1, 1), "four_way", "traffic_light"),
    Junction("B2", *_grid(2, 1), "four_way", "allway_stop"),
    Junction("B3", *_grid(3, 1), "four_way", "traffic_light"),
    Junction("C0", *_grid(0, 2), "corner", "priority"),
    Junction("C1", *_grid(1, 2), "t_junction", "priority"),
    Junction("C2", *_grid(2, 2), "t_junction", "priority"),
    Junction("C3", *_grid(3, 2), "corner", "priority"),
    Junction("RW", ROUNDABOUT_CENTRE[0] - 25.0, ROUNDABOUT_CENTRE[1], "roundabout", "priority"),
    Junction("RN", ROUNDABOUT_CENTRE[0], ROUNDABOUT_CENTRE[1] + 25.0, "roundabout", "priority"),
    Junction("RE", ROUNDABOUT_CENTRE[0] + 25.0, ROUNDABOUT_CENTRE[1], "roundabout", "priority"),
    Junction("RS", ROUNDABOUT_CENTRE[0], ROUNDABOUT_CENTRE[1] - 25.0, "roundabout", "priority"),
    Junction("N", ROUNDABOUT_CENTRE[0], ORIGIN[1] + 300.0, "dead_end", "priority"),
    Junction("E", ROUNDABOUT_CENTRE[0] + 160.0, ROUNDABOUT_CENTRE[1], "dead_end", "priority"),
    Junction("S", ROUNDABOUT_CENTRE[0], ORIGIN[1], "dead_end", "priority"),
)

AVENUE = (("B0", "B1"), ("B1", "B2"), ("B2", "B3"), ("B3", "RW"))
STREETS = (
    ("A0", "A1"),
    ("A1", "A2"),
    ("A2", "A3"),
    ("C0", "C1"),
    ("C1", "C2"),
    ("C2", "C3"),
    ("A0", "B0"),
    ("B0", "C0"),
    ("A1", "B1"),
    ("B1", "C1"),
    ("A2", "B2"),
    ("B2", "C2"),
    ("A3", "B3"),
    ("B3", "C3"),
    ("RN", "N"),
    ("RS", "S"),
    ("RE", "E"),
)
TURN_LANE_EDGES = ("B0B1", "B2B1", "B2B3", "RWB3")  # avenue approaches to signals: +1 left-turn lane
TURN_LANE_LENGTH_M = 40.0
AVENUE_SPEED = 13.89  # m/s (50 km/h); above this netconvert would not guess sidewalks
STREET_SPEED = 11.11
RING_SPEED = 8.33


def _nodes_xml() -> str:
    rows = []
    for j in JUNCTIONS:
        radius = f' radius="{CORNER_RADIUS_M}"' if j.kind == "corner" else ""
        rows.append(f'  <node id="{j.name}" x="{j.x:.2f}" y="{j.y:.2f}" type="{j.control}"{radius}/>')
    return "<nodes>\n" + "\n".join(rows) + "\n</nodes>\n"


def _edge(a: str, b: str, lanes: int, speed: float, priority: int, shape: str = "") -> str:
    eid = f"{a}{b}"
    shape_attr = f' shape="{shape}"' if shape else ""
    head = (
        f'  <edge id="{eid}" from="{a}" to="{b}" numLanes="{lanes}" speed="{speed}" '
        f'priority="{priority}"{shape_attr}'
    )
    if eid in TURN_LANE_EDGES:
        split_lanes = " ".join(str(i) for i in range(lanes + 1))
        return f'{head}>\n    <split pos="-{TURN_LANE_LENGTH_M:.0f}" lanes="{split_lanes}"/>\n  </edge>'
    return head + "/>"


def _ring_shape(a0: float, a1: float, pieces: int = 8) -> str:
    cx, cy = ROUNDABOUT_CENTRE
    pts = []
    for i in range(pieces + 1):
        a = a0 + (a1 - a0) * i / pieces
        pts.append(
            f"{cx + ROUNDABOUT_RADIUS_M * math.cos(a):.2f},{cy + ROUNDABOUT_RADIUS_M * math.sin(a):.2f}"
        )
    return " ".join(pts)


def _edges_xml() -> str:
    rows = []
    for a, b in AVENUE:
        rows += [_edge(a, b, 2, AVENUE_SPEED, 3), _edge(b, a, 2, AVENUE_SPEED, 3)]
    for a, b in STREETS:
        rows += [_edge(a, b, 1, STREET_SPEED, 2), _edge(b, a, 1, STREET_SPEED, 2)]
    quarter = math.pi / 2
    ring = (("RE", "RN", 0), ("RN", "RW", 1), ("RW", "RS", 2), ("RS", "RE", 3))  # counter-clockwise
    for a, b, k in ring:
        rows.append(_edge(a, b, 1, RING_SPEED, 4, shape=_ring_shape(k * quarter, (k + 1) * quarter)))
    return "<edges>\n" + "\n".join(rows) + "\n</edges>\n"


def build_network(workdir: Path, seed: int) -> Path:
    """Write the layout as SUMO XML and build `town.net.xml` in `workdir`; returns its path."""
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "town.nod.xml").write_text(_nodes_xml())
    (workdir / "town.edg.xml").write_text(_edges_xml())
    net = workdir / "town.net.xml"
    run_sumo_tool(
        "netconvert",
        [
            "--node-files",
            "town.nod.xml",
            "--edge-files",
            "town.edg.xml",
            "--output-file",
            net.name,
            "--sidewalks.guess",
            "--crossings.guess",
            "--roundabouts.guess",
            "--junctions.corner-detail",
            "5",
            "--default.lanewidth",
            str(LANE_WIDTH_M),
            "--no-turnarounds",
            "--junctions.limit-turn-speed",
            str(TURN_LATERAL_ACCEL),
            "--offset.disable-normalization",
            "--seed",
            str(seed),
            "--no-warnings",
        ],
        cwd=workdir,
    )
    return net
