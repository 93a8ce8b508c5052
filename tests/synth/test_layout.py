"""Street layouts: the grid generator's options, the shipped town as its "town" preset, a held-out layout
built by SUMO and read by the devkit (issue 18, item 4)."""

from __future__ import annotations

import argparse
import itertools
import json
import re
from collections import Counter
from dataclasses import replace
from pathlib import Path

import pytest

from xhgp.errors import UserError
from xhgp.synth import town
from xhgp.synth.layout import LAYOUTS, TOWN_OPTIONS, LayoutOptions, grid_layout, layout_options_from_dict
from xhgp.synth.resim_bundle import NET, RESIM_DIR, read_layout

DEGREE = {"four_way": 4, "t_junction": 3, "corner": 2, "dead_end": 1}


def _degrees(layout) -> Counter:
    degree: Counter = Counter()
    for r in layout.roads:
        degree[r.a] += 1
        degree[r.b] += 1
    return degree


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_every_preset_is_a_connected_grid_whose_kinds_match_their_roads(name):
    layout = grid_layout(LAYOUTS[name])
    names = [j.name for j in layout.junctions]
    assert len(names) == len(set(names))
    degree = _degrees(layout)
    for j in layout.junctions:
        if j.kind == "roundabout":
            assert degree[j.name] == 1  # one arm; the ring adds two more
        else:
            assert degree[j.name] == DEGREE[j.kind], (j.name, j.kind)
    assert set(degree) <= set(names)
    # connected: a walk over roads and the ring reaches every junction
    links = {n: set() for n in names}
    ring = layout.roundabout.ring if layout.roundabout else ()
    for a, b in [(r.a, r.b) for r in layout.roads] + list(zip(ring, ring[1:] + ring[:1], strict=False)):
        links[a].add(b)
        links[b].add(a)
    seen, todo = set(), [names[0]]
    while todo:
        n = todo.pop()
        if n not in seen:
            seen.add(n)
            todo += links[n]
    assert seen == set(names)


def test_the_town_preset_is_the_shipped_town(demo_root, tmp_path):
    """The "town" preset builds, with SUMO's netconvert, the network the shipped demo was recorded on."""
    shipped = (Path(demo_root) / RESIM_DIR / NET).read_text()
    assert read_layout(demo_root) == town.TOWN_LAYOUT  # no layout.json there: the town
    layout = grid_layout(TOWN_OPTIONS)
    assert layout.turn_lane_edges == ("B0B1", "B2B1", "B2B3", "RWB3")
    assert [(j.name, j.control) for j in layout.junctions if j.control == "traffic_light"] == [
        ("A1", "traffic_light"),
        ("B1", "traffic_light"),
        ("B3", "traffic_light"),
    ]
    built = town.build_network(tmp_path, seed=7, layout=layout)

    def body(text: str) -> str:  # netconvert's header names the run's time and folder
        return re.sub(r"<!--.*?-->", "", text, flags=re.S)

    assert body(built.read_text()) == body(shipped)


def test_the_same_options_give_the_same_layout_and_another_control_seed_other_controls():
    heldout = LAYOUTS["heldout"]
    assert grid_layout(heldout) == grid_layout(replace(heldout))
    other = grid_layout(replace(heldout, control_seed=heldout.control_seed + 1))
    assert [j.control for j in other.junctions] != [j.control for j in grid_layout(heldout).junctions]
    restored = layout_options_from_dict(json.loads(json.dumps(grid_layout(heldout).options)))
    assert grid_layout(restored) == grid_layout(heldout)


def test_options_shape_the_layout():
    o = LayoutOptions(
        columns=5,
        rows=2,
        block_m=100.0,
        avenue_row=0,
        avenue_lanes=3,
        roundabout=False,
        four_way_controls=("allway_stop",),
        t_controls=("traffic_light",),
        street_speed=8.33,
    )
    layout = grid_layout(o)
    assert len(layout.junctions) == 10 and layout.roundabout is None
    assert {r.lanes for r in layout.roads if r.a.startswith("A") and r.b.startswith("A")} == {3}
    assert {r.speed for r in layout.roads if r.lanes == 1} == {8.33}
    assert {j.control for j in layout.junctions if j.kind == "t_junction"} == {"traffic_light"}
    xs = sorted({j.x for j in layout.junctions})
    assert [b - a for a, b in itertools.pairwise(xs)] == [100.0] * 4
    # the avenue's approaches to its signals gain a turn lane: A1..A3 are T-junctions with signals here
    assert set(layout.turn_lane_edges) == {"A0A1", "A2A1", "A1A2", "A3A2", "A2A3", "A4A3"}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"columns": 9}, "use 2-8"),
        ({"block_m": 20.0}, "60-300 m"),
        ({"avenue_row": 5}, "is not a row"),
        ({"avenue_row": None}, "set avenue_row"),
        ({"avenue_lanes": 4}, "1-3 lanes"),
        ({"street_speed": 20.0}, "no sidewalks"),
        ({"four_way_controls": ("roundabout",)}, "choose from"),
        ({"controls": {"B1": "stop_sign"}}, "choose from"),
        ({"columns": 8, "block_m": 200.0}, "does not fit"),
    ],
)
def test_impossible_options_are_one_clear_error(change, message):
    with pytest.raises(UserError, match=message):
        grid_layout(replace(TOWN_OPTIONS, **change))


def _synth_args(**overrides) -> argparse.Namespace:
    from xhgp.cli import build_parser

    argv = ["synth", "--out", "unused"]
    for key, value in overrides.items():
        argv += (
            [f"--{key.replace('_', '-')}", str(value)]
            if value is not True
            else [f"--{key.replace('_', '-')}"]
        )
    return build_parser().parse_args(argv)


def test_the_command_line_changes_a_preset():
    from xhgp.cli.data import layout_options

    assert layout_options(_synth_args()) == TOWN_OPTIONS
    o = layout_options(_synth_args(layout="heldout", grid="4x3", street_speed_kmh=36, no_roundabout=True))
    assert (o.columns, o.rows, o.street_speed, o.roundabout, o.name) == (4, 3, 10.0, False, "heldout+custom")
    assert o.block_m == LAYOUTS["heldout"].block_m
    with pytest.raises(UserError, match="COLSxROWS"):
        layout_options(_synth_args(grid="5by4"))
    with pytest.raises(UserError, match="does not fit"):
        layout_options(_synth_args(grid="8x8", block_m=250))


@pytest.mark.slow  # SUMO simulates a second town
def test_a_held_out_layout_town_is_a_dataroot_the_devkit_reads(tmp_path):
    from nuscenes import NuScenes
    from nuscenes.map_expansion.map_api import NuScenesMap

    from xhgp.synth.pipeline import SynthSettings, synthesize

    out = tmp_path / "heldout"
    summary = synthesize(
        out, SynthSettings(seed=5, scenes={"val": 2}, layout=LAYOUTS["heldout"]), progress=False
    )
    assert summary["layout"] == "heldout" and summary["splits"]["val"]["scenes"] == 2
    assert read_layout(out) == grid_layout(LAYOUTS["heldout"])
    nusc = NuScenes("v1.0-trainval", str(out), verbose=False)
    assert len(nusc.scene) == 2
    nmap = NuScenesMap(str(out), "singapore-onenorth")
    intersections = [r for r in nmap.road_segment if r["is_intersection"]]
    layout = read_layout(out)
    assert len(intersections) >= len([j for j in layout.junctions if j.kind != "dead_end"]) - 3
    xs = [p["x"] for p in nmap.node]
    assert max(xs) > layout.roundabout.centre[0]  # the map reaches the ring, east of the grid
