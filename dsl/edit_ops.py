"""The edit operations of a scenario file as typed, frozen objects: one class per `op`, parsed once from the
validated mapping of one variant (its sweep values substituted), every quantity in SI units (metres,
seconds, radians, m/s, fractions), every check that needs no Scene done here with a located problem.

What needs the Scene - which agent a reference or a selector names, a frame's origin, where a lane walk ends
- is resolved when the edit is applied (`dsl.edits`). Agent selectors stay the validated read-only mappings
of the file (`Selector`): they are a small query language that `dsl.selectors` evaluates against a Scene,
shared with the expectations. An edit's path (`("edits", i)`) locates what goes wrong later too.
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar, Literal

from dsl.context import EditFailed, Located
from dsl.location import Location
from xhgp.constants import HORIZON_S, history_times
from xhgp.problems import DocumentPath, Problem
from xhgp.yaml_source import Source

Selector = Mapping[str, object]  # a validated agent selector (dsl.selectors), read-only
Frame = str  # "focal" (the agent frame), "global" or "agent:<id>"
CROSSWALK_SEARCH_M = 40.0  # on_crosswalk's default `within`, metres


@dataclass(frozen=True)
class Point:
    """A position or displacement (x, y) metres in `frame`."""

    x: float
    y: float
    frame: Frame = "focal"


@dataclass(frozen=True)
class Waypoint:
    """Where an agent is at time t (s, 0 = now): (x, y) metres in `frame`."""

    t: float
    x: float
    y: float
    frame: Frame = "focal"


# --- placements of an inserted agent (exactly one), then a sideways offset ---


@dataclass(frozen=True)
class AtPose:
    """At (x, y) metres, heading yaw rad, in `frame`."""

    x: float
    y: float
    yaw: float
    frame: Frame


@dataclass(frozen=True)
class AlongFrom:
    """`distance` metres ahead of (forward) or behind an agent, along its lane or straight on."""

    agent: str
    distance: float
    forward: bool
    along: Literal["lane", "straight"]

    @property
    def key(self) -> str:
        return "ahead_of" if self.forward else "behind"


@dataclass(frozen=True)
class OnPathOf:
    """On an agent's recorded future at time `at` s (the focal agent's: the only recorded future)."""

    agent: str
    at: float


@dataclass(frozen=True)
class OnCrosswalk:
    """On the first crosswalk within `within` metres along the agent's lane ahead, walking across from
    `side`."""

    agent: str
    within: float
    side: Literal["right", "left"]


@dataclass(frozen=True)
class Placement:
    """Where an inserted agent stands now; lateral_offset metres to the left of its heading."""

    where: AtPose | AlongFrom | OnPathOf | OnCrosswalk
    lateral_offset: float = 0.0


# --- how an inserted agent moved during its history ---


@dataclass(frozen=True)
class Stopped:
    """Standing where it is placed, all history."""

    key: ClassVar[str] = "stopped"  # its key under `motion:`


@dataclass(frozen=True)
class ConstantSpeed:
    """Driving at `speed` m/s along its lane (straight back along its heading off the lanes)."""

    key: ClassVar[str] = "constant_speed"  # its key under `motion:`

    speed: float


@dataclass(frozen=True)
class ThroughWaypoints:
    """Through the waypoints (file order), moved so the last history frame is where it is placed."""

    key: ClassVar[str] = "waypoints"  # its key under `motion:`

    waypoints: tuple[Waypoint, ...]


@dataclass(frozen=True)
class CopyOf:
    """The history of another agent, moved to the placement, plus `shift`."""

    key: ClassVar[str] = "copy_of"  # its key under `motion:`

    agent: str
    shift: Point


Motion = Stopped | ConstantSpeed | ThroughWaypoints | CopyOf


@dataclass(frozen=True)
class CrossPath:
    """Make the agent cross `agent`'s recorded path at time `at` s: by moving it (translate) or changing its
    speed along its own path (retime)."""

    agent: str
    at: float
    method: Literal["translate", "retime"]


@dataclass(frozen=True)
class LaneRadius:
    """Every lane node with a pose within `distance` metres of `around`."""

    around: str
    distance: float


@dataclass(frozen=True)
class RandomLanes:
    """`count` lane nodes drawn at random among those with every pose farther than `farther_than` metres from
    the focal agent's recorded path (its position now and its 6 s future)."""

    count: int
    farther_than: float


# --- the operations ---


@dataclass(frozen=True, kw_only=True)
class Edit:
    """What every edit op has: its index in `edits:` and where it stands in its file."""

    op: ClassVar[str]
    perception: ClassVar[bool] = False  # changes only what the model perceives, not the world (dsl.world)
    index: int
    location: Location

    @property
    def path(self) -> DocumentPath:
        """Its path in the document, for problems located at the edit or below it."""
        return ("edits", self.index)


@dataclass(frozen=True, kw_only=True)
class InsertAgent(Edit):
    """A new agent of `category`; size (width, length, height) metres, None: the category's typical box."""

    op: ClassVar[str] = "insert_agent"
    id: str | None
    category: str
    size: tuple[float | None, float | None, float | None]
    placement: Placement
    motion: Motion


@dataclass(frozen=True, kw_only=True)
class RemoveAgents(Edit):
    op: ClassVar[str] = "remove_agents"
    agents: Selector


CHANGE_KEYS = ("waypoints", "cross_path_of", "shift_time", "scale_speed", "rotate", "shift")


@dataclass(frozen=True, kw_only=True)
class ModifyTrajectory(Edit):
    """Changes to the selected agents' histories, applied in this order: waypoints, scale_speed (a factor),
    shift_time (s), rotate (rad, about the current position, counter-clockwise), shift, cross_path_of."""

    op: ClassVar[str] = "modify_trajectory"
    agents: Selector
    waypoints: tuple[Waypoint, ...] | None = None
    scale_speed: float | None = None
    shift_time: float | None = None
    rotate: float | None = None
    shift: Point | None = None
    cross_path_of: CrossPath | None = None

    @property
    def changes(self) -> list[str]:
        """The changes it asks for, by their file keys."""
        return [k for k in CHANGE_KEYS if getattr(self, k) is not None]


@dataclass(frozen=True, kw_only=True)
class DropLanes(Edit):
    """Lane nodes dropped by id, radius, on the focal path (`all`, or its first n nodes) and/or at random
    away from it."""

    op: ClassVar[str] = "drop_lanes"
    perception: ClassVar[bool] = True
    ids: tuple[int, ...] | None = None
    radius: LaneRadius | None = None
    on_focal_path: Literal["all"] | int | None = None
    random: RandomLanes | None = None


@dataclass(frozen=True, kw_only=True)
class LaneRecall(Edit):
    """Each lane node kept with probability `recall`."""

    op: ClassVar[str] = "lane_recall"
    perception: ClassVar[bool] = True
    recall: float


@dataclass(frozen=True, kw_only=True)
class AgentRecall(Edit):
    """Each history frame of the selected agents (None: those interacting with the focal agent) kept with
    probability `recall`."""

    op: ClassVar[str] = "agent_recall"
    perception: ClassVar[bool] = True
    recall: float
    agents: Selector | None = None


@dataclass(frozen=True, kw_only=True)
class HistoryNoise(Edit):
    """Gaussian noise of `std` metres on the selected agents' (None: all others') history positions."""

    op: ClassVar[str] = "history_noise"
    perception: ClassVar[bool] = True
    std: float
    agents: Selector | None = None


@dataclass(frozen=True, kw_only=True)
class DropEdges(Edit):
    """Graph-level: a `fraction` of the edges of `relation` dropped after the heterograph is built."""

    op: ClassVar[str] = "drop_edges"
    perception: ClassVar[bool] = True
    relation: str
    fraction: float = 1.0


# --- parsing ---


def parse_edits(source: Source, edits: list) -> tuple[tuple[Edit, ...], tuple[Problem, ...]]:
    """Every edit of `edits:` that parses, in file order, and the located problems of those that do not."""
    parsed, problems = [], []
    for i, spec in enumerate(edits):
        at = Located(source, ("edits", i))
        with contextlib.suppress(EditFailed):
            parsed.append(parse_edit(spec, at))
        problems += at.problems
    return tuple(parsed), tuple(problems)


def parse_edit(spec: Mapping, at: Located) -> Edit:
    """One validated edit mapping as its typed op; raises EditFailed with its problem recorded in `at`."""
    index = int(at.path[-1])
    common = {"index": index, "location": Location.of(at.source, at.path)}
    return _PARSERS[EDIT_TYPES[spec["op"]]](spec, at, common)


def _selector(spec: Mapping, key: str = "agents") -> Selector | None:
    return MappingProxyType(spec[key]) if key in spec else None


def _fraction_between_0_and_1(spec: Mapping, key: str, at: Located, default: float | None = None) -> float:
    value = at.quantity(spec, key, "fraction", default)
    if not 0.0 <= value <= 1.0:
        raise at.fail((key,), f"{key} must be between 0 and 1", found=str(value))
    return value


def _point(spec: Mapping, at: Located, rel: DocumentPath, default: float | None = None) -> Point:
    return Point(
        at.quantity(spec, "x", "length", default, rel),
        at.quantity(spec, "y", "length", default, rel),
        str(spec.get("frame", "focal")),
    )


def _future_time(spec: Mapping, key: str, at: Located, rel: DocumentPath) -> float:
    t = at.grid_time(spec, key, rel=rel)
    if not 0.0 < t <= HORIZON_S:
        raise at.fail(
            (*rel, key), "time outside the recorded future", expected="0 s < t <= 6 s", found=f"{t} s"
        )
    return t


def _waypoints(items: list, at: Located, rel: DocumentPath) -> tuple[Waypoint, ...]:
    """Waypoints in file order; their times must differ and cover the history (-2 s to 0 s)."""
    waypoints = tuple(
        Waypoint(
            at.quantity(wp, "t", "time", rel=(*rel, i)),
            at.quantity(wp, "x", "length", rel=(*rel, i)),
            at.quantity(wp, "y", "length", rel=(*rel, i)),
            str(wp.get("frame", "focal")),
        )
        for i, wp in enumerate(items)
    )
    ts = sorted(w.t for w in waypoints)
    if any(b - a <= 0 for a, b in itertools.pairwise(ts)):
        raise at.fail(rel, "waypoint times must differ", found=str(ts))
    if ts[0] > history_times()[0] + 1e-9 or ts[-1] < 0.0 - 1e-9:
        raise at.fail(
            rel,
            "waypoints must cover the history",
            expected="times from -2 s to 0 s",
            found=f"{ts[0]} s to {ts[-1]} s",
        )
    return waypoints


def _placement(spec: Mapping, at: Located) -> Placement:
    rel: DocumentPath = ("placement",)
    where: AtPose | AlongFrom | OnPathOf | OnCrosswalk
    if "at" in spec:
        pose = spec["at"]
        point = _point(pose, at, (*rel, "at"))
        yaw = at.quantity(pose, "yaw", "angle", 0.0, (*rel, "at"))
        where = AtPose(point.x, point.y, yaw, point.frame)
    elif "on_path_of" in spec:
        ref = spec["on_path_of"]
        where = OnPathOf(str(ref["agent"]), _future_time(ref, "at", at, (*rel, "on_path_of")))
    elif "on_crosswalk" in spec:
        cross = spec["on_crosswalk"]
        within = at.quantity(cross, "within", "length", CROSSWALK_SEARCH_M, (*rel, "on_crosswalk"))
        where = OnCrosswalk(str(cross.get("agent", "focal")), within, cross.get("from", "right"))
    else:
        key = "ahead_of" if "ahead_of" in spec else "behind"
        ref = spec[key]
        d = at.quantity(ref, "distance", "length", rel=(*rel, key))
        if d < 0:
            raise at.fail((*rel, key, "distance"), "distance must be positive", found=str(d))
        where = AlongFrom(str(ref["agent"]), d, key == "ahead_of", ref.get("along", "lane"))
    return Placement(where, at.quantity(spec, "lateral_offset", "length", 0.0, rel))


def _motion(spec: Mapping, at: Located) -> Motion:
    rel: DocumentPath = ("motion",)
    if "stopped" in spec:
        return Stopped()
    if "constant_speed" in spec:
        return ConstantSpeed(at.quantity(spec, "constant_speed", "speed", rel=rel))
    if "waypoints" in spec:
        return ThroughWaypoints(_waypoints(spec["waypoints"], at, (*rel, "waypoints")))
    copy = spec["copy_of"]
    shift = _point(copy.get("shift", {}), at, (*rel, "copy_of", "shift"), default=0.0)
    return CopyOf(str(copy["agent"]), shift)


def _insert_agent(spec: Mapping, at: Located, common: dict) -> InsertAgent:
    size = spec.get("size", {})
    return InsertAgent(
        **common,
        id=spec.get("id"),
        category=str(spec["category"]),
        size=tuple(
            None if k not in size else at.quantity(size, k, "length", rel=("size",))
            for k in ("width", "length", "height")
        ),
        placement=_placement(spec["placement"], at),
        motion=_motion(spec.get("motion", {"stopped": True}), at),
    )


def _remove_agents(spec: Mapping, at: Located, common: dict) -> RemoveAgents:
    return RemoveAgents(**common, agents=_selector(spec))


def _modify_trajectory(spec: Mapping, at: Located, common: dict) -> ModifyTrajectory:
    if not any(k in spec for k in CHANGE_KEYS):
        raise at.fail(
            (),
            "modify_trajectory needs at least one change",
            expected="shift, rotate, scale_speed, shift_time, waypoints or cross_path_of",
        )
    cross = spec.get("cross_path_of")
    return ModifyTrajectory(
        **common,
        agents=_selector(spec),
        waypoints=_waypoints(spec["waypoints"], at, ("waypoints",)) if "waypoints" in spec else None,
        scale_speed=float(spec["scale_speed"]) if "scale_speed" in spec else None,
        shift_time=at.grid_time(spec, "shift_time") if "shift_time" in spec else None,
        rotate=at.quantity(spec, "rotate", "angle") if "rotate" in spec else None,
        shift=_point(spec["shift"], at, ("shift",), default=0.0) if "shift" in spec else None,
        cross_path_of=None
        if cross is None
        else CrossPath(
            str(cross["agent"]),
            _future_time(cross, "at", at, ("cross_path_of",)),
            cross.get("method", "translate"),
        ),
    )


def _drop_lanes(spec: Mapping, at: Located, common: dict) -> DropLanes:
    if not any(k in spec for k in ("ids", "radius", "on_focal_path", "random")):
        raise at.fail((), "drop_lanes needs ids, radius, on_focal_path or random")
    radius = spec.get("radius")
    on = spec.get("on_focal_path")
    drawn = spec.get("random")
    return DropLanes(
        **common,
        ids=tuple(int(i) for i in spec["ids"]) if "ids" in spec else None,
        radius=None
        if radius is None
        else LaneRadius(
            str(radius.get("around", "focal")),
            at.quantity(radius, "distance", "length", rel=("radius",)),
        ),
        on_focal_path=None if on is None else ("all" if on == "all" else int(on["first"])),
        random=None
        if drawn is None
        else RandomLanes(
            int(drawn["count"]),
            at.quantity(drawn, "farther_than", "length", default=0.0, rel=("random",)),
        ),
    )


def _lane_recall(spec: Mapping, at: Located, common: dict) -> LaneRecall:
    return LaneRecall(**common, recall=_fraction_between_0_and_1(spec, "recall", at))


def _agent_recall(spec: Mapping, at: Located, common: dict) -> AgentRecall:
    return AgentRecall(**common, recall=_fraction_between_0_and_1(spec, "recall", at), agents=_selector(spec))


def _history_noise(spec: Mapping, at: Located, common: dict) -> HistoryNoise:
    std = at.quantity(spec, "std", "length")
    if std < 0:
        raise at.fail(("std",), "std must be >= 0", found=str(std))
    return HistoryNoise(**common, std=std, agents=_selector(spec))


def _drop_edges(spec: Mapping, at: Located, common: dict) -> DropEdges:
    return DropEdges(
        **common,
        relation=str(spec["relation"]),
        fraction=_fraction_between_0_and_1(spec, "fraction", at, 1.0),
    )


_PARSERS: dict[type[Edit], Callable[[Mapping, Located, dict], Edit]] = {
    InsertAgent: _insert_agent,
    RemoveAgents: _remove_agents,
    ModifyTrajectory: _modify_trajectory,
    DropLanes: _drop_lanes,
    LaneRecall: _lane_recall,
    AgentRecall: _agent_recall,
    HistoryNoise: _history_noise,
    DropEdges: _drop_edges,
}
EDIT_TYPES: dict[str, type[Edit]] = {op_type.op: op_type for op_type in _PARSERS}
