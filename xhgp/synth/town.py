"""The synthetic town's road network: a street layout (`xhgp/synth/layout.py`) built into a SUMO network
with netconvert.

The shipped layout, `"town"` (SUMO metres before the offset; north is +y):

    A0 --- A1(tls,T) --- A2(T) --- A3                    N
    |        |            |         |                    |
    B0(T) == B1(tls) ==== B2(stop) = B3(tls) ====== (roundabout) --- E
    |        |            |         |                    |
    C0 --- C1(T) ------- C2(T) --- C3                    S

`==` is a two-lane avenue with a left-turn lane before the signals; the rest are one lane per direction.
netconvert adds sidewalks, crosswalks at every junction, walking areas and the roundabout's right of way.
Every layout lies inside the `singapore-onenorth` canvas, the map name that the devkit insists on (see
`reference/nuscenes-format.md`).
"""

from __future__ import annotations

from pathlib import Path

from xhgp.synth.layout import CANVAS_M, TOWN_OPTIONS, TownLayout, grid_layout, ring_shape
from xhgp.synth.sumo_tools import run_sumo_tool

MAP_NAME = "singapore-onenorth"
__all__ = ["CANVAS_M", "MAP_NAME", "TOWN_LAYOUT", "build_network"]
LANE_WIDTH_M = 3.2
TURN_LATERAL_ACCEL = 3.5  # m/s^2: junction speeds for comfortable turns (netconvert's default is 5.5)
CORNER_RADIUS_M = 12.0  # the grid's 90 deg bends: a street corner, not a junction's tight turn
TURN_LANE_LENGTH_M = 40.0
RING_PRIORITY = 4

TOWN_LAYOUT = grid_layout(TOWN_OPTIONS)


def _nodes_xml(layout: TownLayout) -> str:
    rows = []
    for j in layout.junctions:
        radius = f' radius="{CORNER_RADIUS_M}"' if j.kind == "corner" else ""
        rows.append(f'  <node id="{j.name}" x="{j.x:.2f}" y="{j.y:.2f}" type="{j.control}"{radius}/>')
    return "<nodes>\n" + "\n".join(rows) + "\n</nodes>\n"


def _edge(a: str, b: str, lanes: int, speed: float, priority: int, turn_lane: bool, shape: str = "") -> str:
    shape_attr = f' shape="{shape}"' if shape else ""
    head = (
        f'  <edge id="{a}{b}" from="{a}" to="{b}" numLanes="{lanes}" speed="{speed}" '
        f'priority="{priority}"{shape_attr}'
    )
    if turn_lane:
        split_lanes = " ".join(str(i) for i in range(lanes + 1))
        return f'{head}>\n    <split pos="-{TURN_LANE_LENGTH_M:.0f}" lanes="{split_lanes}"/>\n  </edge>'
    return head + "/>"


def _edges_xml(layout: TownLayout) -> str:
    turns = set(layout.turn_lane_edges)
    rows = []
    for r in layout.roads:
        for a, b in ((r.a, r.b), (r.b, r.a)):
            rows.append(_edge(a, b, r.lanes, r.speed, r.priority, f"{a}{b}" in turns))
    ring = layout.roundabout
    if ring is not None:
        names = ring.ring
        for k in range(4):
            a, b = names[k], names[(k + 1) % 4]
            rows.append(_edge(a, b, 1, ring.speed, RING_PRIORITY, False, shape=ring_shape(ring, k)))
    return "<edges>\n" + "\n".join(rows) + "\n</edges>\n"


def build_network(workdir: Path, seed: int, layout: TownLayout = TOWN_LAYOUT) -> Path:
    """Write `layout` as SUMO XML and build `town.net.xml` in `workdir`; returns its path."""
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "town.nod.xml").write_text(_nodes_xml(layout))
    (workdir / "town.edg.xml").write_text(_edges_xml(layout))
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
