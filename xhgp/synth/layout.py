"""A street layout for the synthetic town: junctions, two-way roads and an optional roundabout.

A `TownLayout` is what `town.build_network` turns into SUMO XML. `grid_layout(LayoutOptions)` makes one from
a few options (grid size, block length, which row is the avenue and its lane count, junction controls,
roundabout, speed limits); `LAYOUTS` names the presets, `"town"` being the layout every shipped dataroot
was made with. Coordinates are the map frame in metres (north is +y).
"""

from __future__ import annotations

import math
import random
import string
from dataclasses import asdict, dataclass, field

from xhgp.errors import UserError

CANVAS_M = (1585.6, 2025.0)  # the devkit's hard-coded onenorth canvas, width x height
ORIGIN = (400.0, 900.0)  # where the layout's south-west junction lands in the map frame, metres
CANVAS_MARGIN_M = 50.0
MAX_SIDEWALK_SPEED = 13.89  # m/s: above this netconvert does not guess sidewalks (and so no crosswalks)
ROUNDABOUT_RADIUS_M = 25.0
ROUNDABOUT_ARM_M = 160.0  # from the ring's centre to the east arm's dead end

JUNCTION_KINDS = ("four_way", "t_junction", "corner", "roundabout", "dead_end")
CONTROLS = ("traffic_light", "priority", "allway_stop", "right_before_left")  # SUMO node types


@dataclass(frozen=True)
class Junction:
    """A named junction of the layout: `kind` is one of JUNCTION_KINDS, `control` a SUMO node type."""

    name: str
    x: float  # map frame, metres
    y: float
    kind: str
    control: str


@dataclass(frozen=True)
class Road:
    """A two-way road from junction `a` to `b`: `lanes` per direction, `speed` m/s, SUMO `priority`."""

    a: str
    b: str
    lanes: int
    speed: float
    priority: int


@dataclass(frozen=True)
class Roundabout:
    """A one-way counter-clockwise ring of four junctions around `centre`, `radius` metres."""

    centre: tuple[float, float]
    radius: float
    speed: float
    ring: tuple[str, str, str, str] = ("RE", "RN", "RW", "RS")  # counter-clockwise from east


@dataclass(frozen=True)
class TownLayout:
    """A whole street layout. `turn_lane_edges`: directed edges (`AB`) that gain a left-turn lane before
    their end; `options`: what made it (the `LayoutOptions` as a dict), kept with the dataroot."""

    name: str
    junctions: tuple[Junction, ...]
    roads: tuple[Road, ...]
    roundabout: Roundabout | None
    turn_lane_edges: tuple[str, ...]
    options: dict = field(default_factory=dict, compare=False)

    def edge_ends(self) -> dict[str, tuple[str, str]]:
        """{directed edge id: (from, to)} for every road, both directions (ring edges excluded)."""
        out = {f"{r.a}{r.b}": (r.a, r.b) for r in self.roads}
        return out | {f"{r.b}{r.a}": (r.b, r.a) for r in self.roads}

    def junction_names(self) -> set[str]:
        return {j.name for j in self.junctions}

    def describe(self) -> dict:
        """The layout as JSON-ready data (name, options, counts), for `layout.json` beside a dataroot."""
        kinds: dict[str, int] = {}
        for j in self.junctions:
            key = f"{j.kind}/{j.control}"
            kinds[key] = kinds.get(key, 0) + 1
        return {
            "name": self.name,
            "options": self.options,
            "junctions": len(self.junctions),
            "roads": len(self.roads),
            "junction_kinds": dict(sorted(kinds.items())),
            "roundabout": asdict(self.roundabout) if self.roundabout else None,
        }


@dataclass(frozen=True)
class LayoutOptions:
    """How `grid_layout` draws a town.

    columns x rows junctions `block_m` apart; `avenue_row` (0 = the northern row, None: no avenue) has
    `avenue_lanes` lanes per direction and a left-turn lane before each signal; `roundabout` adds a ring
    east of the avenue's end with three dead-end arms. Controls: `controls` pins named junctions (`"B1":
    "traffic_light"`); the rest are drawn with `control_seed` from `four_way_controls` / `t_controls`.
    Speeds in m/s."""

    name: str = "grid"
    columns: int = 4
    rows: int = 3
    block_m: float = 150.0
    avenue_row: int | None = 1
    avenue_lanes: int = 2
    street_lanes: int = 1
    roundabout: bool = True
    avenue_speed: float = 13.89
    street_speed: float = 11.11
    ring_speed: float = 8.33
    four_way_controls: tuple[str, ...] = ("traffic_light", "allway_stop", "priority")
    t_controls: tuple[str, ...] = ("priority", "traffic_light", "right_before_left")
    controls: dict[str, str] = field(default_factory=dict)
    control_seed: int = 0

    def check(self) -> None:
        """Raise UserError naming the first option that cannot make a town."""
        if not 2 <= self.columns <= 8 or not 2 <= self.rows <= 8:
            raise UserError(f"layout {self.name}: the grid is {self.columns}x{self.rows}; use 2-8 each way")
        if not 60.0 <= self.block_m <= 300.0:
            raise UserError(f"layout {self.name}: block_m {self.block_m} m; use 60-300 m between junctions")
        if self.avenue_row is not None and not 0 <= self.avenue_row < self.rows:
            raise UserError(
                f"layout {self.name}: avenue_row {self.avenue_row} is not a row of 0-{self.rows - 1}"
            )
        if self.roundabout and self.avenue_row is None:
            raise UserError(
                f"layout {self.name}: the roundabout sits at the avenue's east end: set avenue_row"
            )
        for key in ("avenue_lanes", "street_lanes"):
            if not 1 <= getattr(self, key) <= 3:
                raise UserError(
                    f"layout {self.name}: {key} {getattr(self, key)}; use 1-3 lanes per direction"
                )
        for key in ("avenue_speed", "street_speed", "ring_speed"):
            v = getattr(self, key)
            if not 2.0 <= v <= MAX_SIDEWALK_SPEED:
                raise UserError(
                    f"layout {self.name}: {key} {v} m/s; use 2-{MAX_SIDEWALK_SPEED} m/s (faster roads get "
                    "no sidewalks or crosswalks from netconvert)"
                )
        for key in ("four_way_controls", "t_controls"):
            bad = [c for c in getattr(self, key) if c not in CONTROLS]
            if bad or not getattr(self, key):
                raise UserError(
                    f"layout {self.name}: {key} {list(getattr(self, key))}; choose from {CONTROLS}"
                )
        for name, control in self.controls.items():
            if control not in CONTROLS:
                raise UserError(
                    f"layout {self.name}: junction {name} control {control!r}; choose from {CONTROLS}"
                )
        width = (self.columns - 1) * self.block_m + (
            self.block_m + ROUNDABOUT_ARM_M if self.roundabout else 0.0
        )
        height = (self.rows - 1) * self.block_m
        if (
            ORIGIN[0] + width > CANVAS_M[0] - CANVAS_MARGIN_M
            or ORIGIN[1] + height > CANVAS_M[1] - CANVAS_MARGIN_M
        ):
            raise UserError(
                f"layout {self.name}: {width:.0f} x {height:.0f} m does not fit the map canvas from {ORIGIN}: "
                "use fewer columns or rows or shorter blocks"
            )


def _name(col: int, row: int) -> str:
    return f"{string.ascii_uppercase[row]}{col}"


def _kind(col: int, row: int, o: LayoutOptions, east_arm: bool) -> str:
    edge_cols = (col == 0) + (col == o.columns - 1 and not east_arm)
    edge_rows = (row == 0) + (row == o.rows - 1)
    if edge_cols and edge_rows:
        return "corner"
    return "t_junction" if edge_cols or edge_rows else "four_way"


def grid_layout(o: LayoutOptions) -> TownLayout:
    """A grid town of `o`: junctions, streets (rows west to east, then columns north to south), the avenue
    and the roundabout with its arms. The same options give the same layout."""
    o.check()
    rng = random.Random(o.control_seed)  # stdlib: the parser imports this module, and numpy is heavy
    junctions: list[Junction] = []
    for row in range(o.rows):
        for col in range(o.columns):
            east_arm = o.roundabout and row == o.avenue_row and col == o.columns - 1
            kind = _kind(col, row, o, east_arm)
            name = _name(col, row)
            drawn = {
                "corner": ("priority",),
                "t_junction": o.t_controls,
                "four_way": o.four_way_controls,
            }[kind]
            control = drawn[rng.randrange(len(drawn))]
            x = ORIGIN[0] + col * o.block_m
            y = ORIGIN[1] + (o.rows - 1 - row) * o.block_m
            junctions.append(Junction(name, x, y, kind, o.controls.get(name, control)))

    avenue: list[Road] = []
    streets: list[Road] = []
    for row in range(o.rows):
        for col in range(o.columns - 1):
            a, b = _name(col, row), _name(col + 1, row)
            if row == o.avenue_row:
                avenue.append(Road(a, b, o.avenue_lanes, o.avenue_speed, 3))
            else:
                streets.append(Road(a, b, o.street_lanes, o.street_speed, 2))
    for col in range(o.columns):
        for row in range(o.rows - 1):
            streets.append(Road(_name(col, row), _name(col, row + 1), o.street_lanes, o.street_speed, 2))

    roundabout = None
    if o.roundabout:
        end = _name(o.columns - 1, o.avenue_row)
        cx = ORIGIN[0] + (o.columns - 1) * o.block_m + o.block_m
        cy = ORIGIN[1] + (o.rows - 1 - o.avenue_row) * o.block_m
        r = ROUNDABOUT_RADIUS_M
        roundabout = Roundabout((cx, cy), r, o.ring_speed)
        top, bottom = ORIGIN[1] + (o.rows - 1) * o.block_m, ORIGIN[1]
        junctions += [
            Junction("RW", cx - r, cy, "roundabout", "priority"),
            Junction("RN", cx, cy + r, "roundabout", "priority"),
            Junction("RE", cx + r, cy, "roundabout", "priority"),
            Junction("RS", cx, cy - r, "roundabout", "priority"),
            Junction("N", cx, max(top, cy + r + 60.0), "dead_end", "priority"),
            Junction("E", cx + ROUNDABOUT_ARM_M, cy, "dead_end", "priority"),
            Junction("S", cx, min(bottom, cy - r - 60.0), "dead_end", "priority"),
        ]
        avenue.append(Road(end, "RW", o.avenue_lanes, o.avenue_speed, 3))
        streets += [
            Road(arm, dead, o.street_lanes, o.street_speed, 2)
            for arm, dead in (("RN", "N"), ("RS", "S"), ("RE", "E"))
        ]

    control = {j.name: j.control for j in junctions}
    turn_lanes = tuple(
        f"{a}{b}"
        for road in avenue
        for a, b in ((road.a, road.b), (road.b, road.a))
        if control[b] == "traffic_light"
    )
    return TownLayout(o.name, tuple(junctions), tuple(avenue + streets), roundabout, turn_lanes, _as_dict(o))


def _as_dict(o: LayoutOptions) -> dict:
    d = asdict(o)
    d["four_way_controls"], d["t_controls"] = list(o.four_way_controls), list(o.t_controls)
    return d


def layout_options_from_dict(d: dict) -> LayoutOptions:
    """The inverse of `TownLayout.options` (JSON lists back to tuples); unknown keys are a TypeError."""
    d = dict(d)
    for key in ("four_way_controls", "t_controls"):
        if key in d:
            d[key] = tuple(d[key])
    return LayoutOptions(**d)


def ring_shape(roundabout: Roundabout, quarter: int, pieces: int = 8) -> str:
    """SUMO shape of the ring's `quarter`-th arc (0: east to north), counter-clockwise."""
    cx, cy = roundabout.centre
    a0, a1 = quarter * math.pi / 2, (quarter + 1) * math.pi / 2
    pts = []
    for i in range(pieces + 1):
        a = a0 + (a1 - a0) * i / pieces
        pts.append(f"{cx + roundabout.radius * math.cos(a):.2f},{cy + roundabout.radius * math.sin(a):.2f}")
    return " ".join(pts)


# The shipped town: a 4 x 3 grid with a two-lane avenue in the middle row ending at a roundabout.
TOWN_OPTIONS = LayoutOptions(
    name="town",
    controls={
        "A1": "traffic_light",
        "A2": "priority",
        "B0": "right_before_left",
        "B1": "traffic_light",
        "B2": "allway_stop",
        "B3": "traffic_light",
        "C1": "priority",
        "C2": "priority",
    },
)

LAYOUTS: dict[str, LayoutOptions] = {
    "town": TOWN_OPTIONS,
    # Held out of training (MODEL.md): a denser 5 x 4 grid of 30 km/h streets, one-lane avenue of 40 km/h
    # in the third row, signals and all-way stops drawn by seed, and a roundabout.
    "heldout": LayoutOptions(
        name="heldout",
        columns=5,
        rows=4,
        block_m=110.0,
        avenue_row=2,
        avenue_lanes=2,
        avenue_speed=11.11,
        street_speed=8.33,
        ring_speed=6.94,
        control_seed=11,
    ),
    # A second training layout: a 3 x 4 grid without a roundabout, long blocks, a three-lane avenue.
    "grid-3x4": LayoutOptions(
        name="grid-3x4",
        columns=3,
        rows=4,
        block_m=180.0,
        avenue_row=1,
        avenue_lanes=3,
        roundabout=False,
        control_seed=3,
    ),
}


def named_layout(name: str) -> LayoutOptions:
    if name not in LAYOUTS:
        raise UserError(f"unknown layout {name!r}: choose one of {', '.join(LAYOUTS)}")
    return LAYOUTS[name]
