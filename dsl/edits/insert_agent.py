"""`insert_agent`: a new agent of a category, placed (at a pose, ahead of or behind an agent along its lane,
on the focal agent's recorded path, or on a crosswalk ahead) and given a history (stopped, at a constant
speed along its lane, through waypoints, or a copy of another agent's)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from dsl.context import EditContext, Located
from dsl.edit_ops import (
    CROSSWALK_SEARCH_M,
    AlongFrom,
    AtPose,
    Edit,
    OnCrosswalk,
    OnPathOf,
    Placement,
    Point,
    Waypoint,
    future_time,
    point,
    waypoints,
)
from dsl.edits.agent_states import TIMES, agent_state, waypoint_positions
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import AGENT_REFERENCE, FRAME, WAYPOINTS, closed, op_schema, quantity
from dsl.edits.schema_parts import point as point_schema
from dsl.kinematics import headings_from_motion
from dsl.placement import _dir, place, walk_lanes
from dsl.selectors import resolve_agent
from xhgp.data.agent_attributes import ATTRIBUTE_NAMES, check_attribute, standing_attribute
from xhgp.data.scene import Scene, node_type_of
from xhgp.problems import DocumentPath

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


DEFAULT_SIZE = {  # (width, length, height) m, typical nuScenes boxes
    "vehicle.car": (1.9, 4.6, 1.6),
    "vehicle.truck": (2.5, 8.0, 3.3),
    "vehicle.bus.rigid": (2.55, 11.5, 3.2),
    "vehicle.bus.bendy": (2.9, 17.0, 3.4),
    "vehicle.motorcycle": (0.8, 2.1, 1.5),
    "vehicle.bicycle": (0.65, 1.8, 1.7),
    "vehicle.trailer": (2.3, 10.0, 3.8),
    "vehicle.construction": (2.8, 6.5, 3.2),
    "vehicle.emergency.police": (2.0, 5.0, 1.8),
    "human.pedestrian.adult": (0.67, 0.72, 1.76),
    "human.pedestrian.child": (0.5, 0.5, 1.3),
}


PLACEMENT_SCHEMA = closed(
    {
        "at": closed(
            {
                "x": quantity("length", "x"),
                "y": quantity("length", "y"),
                "yaw": quantity("angle", "heading"),
                "frame": FRAME,
            },
            ("x", "y"),
        ),
        "ahead_of": closed(
            {
                "agent": AGENT_REFERENCE,
                "distance": quantity("length", "gap between the two box centres"),
                "along": {"enum": ["lane", "straight"]},
            },
            ("agent", "distance"),
        ),
        "behind": closed(
            {
                "agent": AGENT_REFERENCE,
                "distance": quantity("length", "gap"),
                "along": {"enum": ["lane", "straight"]},
            },
            ("agent", "distance"),
        ),
        "on_path_of": closed(
            {"agent": AGENT_REFERENCE, "at": quantity("time", "time along its recorded future")},
            ("agent", "at"),
        ),
        "on_crosswalk": closed(
            {
                "agent": {
                    "type": "string",
                    "minLength": 1,
                    "description": "whose lane ahead (default focal)",
                },
                "within": quantity("length", "how far along the lanes ahead to look for a crosswalk"),
                "from": {
                    "enum": ["right", "left"],
                    "description": "the side of the road the pedestrian comes from (default right): it faces the"
                    " other side",
                },
            },
            description="on the first pedestrian crossing the agent's lane walk meets ahead, where the lane"
            " crosses it; facing across the road",
        ),
        "lateral_offset": quantity("length", "to the left (+) or right (-) of the placement"),
    },
    description="exactly one of at, ahead_of, behind, on_path_of, on_crosswalk; plus lateral_offset",
    oneOf=[{"required": [key]} for key in ("at", "ahead_of", "behind", "on_path_of", "on_crosswalk")],
)
MOTION_SCHEMA = closed(
    {
        "stopped": {"const": True},
        "constant_speed": quantity("speed", "speed along the lane (or heading)"),
        "waypoints": WAYPOINTS,
        "copy_of": closed({"agent": AGENT_REFERENCE, "shift": point_schema()}, ("agent",)),
    },
    description="exactly one of stopped, constant_speed, waypoints, copy_of",
    minProperties=1,
    maxProperties=1,
)


@dataclass(frozen=True, kw_only=True)
class InsertAgent(Edit):
    """A new agent of `category`; size (width, length, height) metres, None: the category's typical box;
    attribute: nuScenes' attribute the perception gives it (None: `vehicle.parked` for a stopped vehicle,
    `standing_attribute`, else from its motion, `agent_states.attribute_of_motion`)."""

    op: ClassVar[str] = "insert_agent"
    schema: ClassVar[dict] = op_schema(
        "insert_agent",
        "insert a new agent",
        {
            "id": {"type": "string", "pattern": "^[A-Za-z][A-Za-z0-9_-]*(?!\\n)$"},
            "category": {"type": "string", "pattern": "^(vehicle|human)\\."},
            "size": closed({k: quantity("length", k) for k in ("width", "length", "height")}),
            "placement": PLACEMENT_SCHEMA,
            "motion": MOTION_SCHEMA,
            "attribute": {
                "type": "string",
                "enum": list(ATTRIBUTE_NAMES),
                "description": "nuScenes' attribute now; default: vehicle.parked for a stopped vehicle "
                "(the re-simulator keeps it standing), else what its motion says",
            },
        },
        ("category", "placement"),
    )
    id: str | None
    category: str
    size: tuple[float | None, float | None, float | None]
    placement: Placement
    motion: Motion
    attribute: str | None = None

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> InsertAgent:
        """The op of one validated `insert_agent` mapping (`Edit.parse`)."""
        size = spec.get("size", {})
        return cls(
            **common,
            id=spec.get("id"),
            category=str(spec["category"]),
            size=tuple(
                None if k not in size else at.quantity(size, k, "length", rel=("size",))
                for k in ("width", "length", "height")
            ),
            placement=_placement(spec["placement"], at),
            motion=_motion(spec.get("motion", {"stopped": True}), at),
            attribute=spec.get("attribute"),
        )


def _placement(spec: Mapping, at: Located) -> Placement:
    rel: DocumentPath = ("placement",)
    where: AtPose | AlongFrom | OnPathOf | OnCrosswalk
    if "at" in spec:
        pose = spec["at"]
        xy = point(pose, at, (*rel, "at"))
        yaw = at.quantity(pose, "yaw", "angle", 0.0, (*rel, "at"))
        where = AtPose(xy.x, xy.y, yaw, xy.frame)
    elif "on_path_of" in spec:
        ref = spec["on_path_of"]
        where = OnPathOf(str(ref["agent"]), future_time(ref, "at", at, (*rel, "on_path_of")))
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
        return ThroughWaypoints(waypoints(spec["waypoints"], at, (*rel, "waypoints")))
    copy = spec["copy_of"]
    shift = point(copy.get("shift", {}), at, (*rel, "copy_of", "shift"), default=0.0)
    return CopyOf(str(copy["agent"]), shift)


def _behind_along_lane(scene: Scene, pos: np.ndarray, heading: float, speed: float) -> np.ndarray | None:
    """History positions [5, 2] of an agent that drove at `speed` along the lane it is on now, or None."""
    out = [pos]
    for t in TIMES[-2::-1]:  # -0.5, -1.0, ... -2.0 s
        if speed * -t < 1e-6:
            out.append(pos)
            continue
        walked = walk_lanes(scene, pos, heading, speed * -t, forward=False)
        if walked is None:
            return None
        out.append(walked[0])
    return np.array(out[::-1])


@register(InsertAgent)
def insert_agent(scene: Scene, edit: InsertAgent, ctx: EditContext) -> Scene:
    category = edit.category
    token = edit.id or f"inserted{ctx.path[-1]}"
    if token == "focal" or any(a.instance_token == token for a in scene.agents):
        raise ctx.fail(("id",), f"an agent {token!r} already exists", expected="a new id")
    default = DEFAULT_SIZE.get(
        category,
        DEFAULT_SIZE["human.pedestrian.adult" if node_type_of(category) == "pedestrian" else "vehicle.car"],
    )
    size = tuple(given if given is not None else default[i] for i, given in enumerate(edit.size))
    pos, heading = place(scene, edit.placement, ctx)
    motion = edit.motion
    if isinstance(motion, Stopped):
        xy = np.repeat(pos[None], len(TIMES), axis=0)
    elif isinstance(motion, ConstantSpeed):
        v = motion.speed
        xy = _behind_along_lane(scene, pos, heading, v)
        if xy is None:  # no lane under it: straight back along its heading
            xy = pos + TIMES[:, None] * v * _dir(heading)
    elif isinstance(motion, ThroughWaypoints):
        xy = waypoint_positions(scene, motion.waypoints, ctx, ("motion", "waypoints"))
        xy = xy - xy[-1] + pos  # the placement says where it is now
    else:
        src = resolve_agent(scene, motion.agent, ctx, ("motion", "copy_of", "agent"))
        shift = np.array([motion.shift.x, motion.shift.y])
        xy = src.history[:, :2] - src.position + pos + shift
    headings = headings_from_motion(xy, heading)
    headings[-1] = heading if isinstance(motion, Stopped) else headings[-1]
    attribute = edit.attribute
    if attribute is not None and (problem := check_attribute(attribute, category)):
        raise ctx.fail(("attribute",), problem, expected="an attribute of the agent's category")
    if attribute is None and isinstance(motion, Stopped):
        attribute = standing_attribute(category)
    agent = agent_state(token, category, xy, headings, size, attribute=attribute)
    ctx.mark_moved(token)
    out = replace(scene, agents=(*scene.agents, agent))
    return with_provenance(
        out,
        ctx,
        "insert_agent",
        f"{category} {token!r} at ({pos[0]:.1f}, {pos[1]:.1f}) m, "
        f"heading {math.degrees(heading):.0f} deg, {motion.key}",
    )
