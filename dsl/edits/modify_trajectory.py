"""`modify_trajectory`: the selected agents' histories changed - through waypoints, speed scaled, shifted in
time, rotated, moved, or made to cross the focal agent's recorded path - their kinematics kept consistent.

Other agents have no recorded future in a Scene: where an edit needs one (cross_path_of, shift_time) the
agent is extrapolated at its current velocity, which is also what the model can infer from its history."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import shapely

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit, Point, Selector, Waypoint, future_time, point, selector, waypoints
from dsl.edits.agent_states import TIMES, attribute_of_motion, replace_agent, velocity_now, waypoint_positions
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import (
    AGENT_REFERENCE,
    PARAM_REF,
    SELECTOR,
    WAYPOINTS,
    closed,
    op_schema,
    quantity,
)
from dsl.edits.schema_parts import point as point_schema
from dsl.kinematics import derived_history, headings_from_motion
from dsl.placement import _dir, arclength, frame_to_focal, lane_polyline, point_on_future
from dsl.selectors import resolve_agent, select
from xhgp.constants import FRAME_S, wrap_angle
from xhgp.data.scene import AgentState, Scene

CHANGE_KEYS = ("waypoints", "cross_path_of", "shift_time", "scale_speed", "rotate", "shift")


@dataclass(frozen=True)
class CrossPath:
    """Make the agent cross `agent`'s recorded path at time `at` s: by moving it (translate) or changing its
    speed along its own path (retime)."""

    agent: str
    at: float
    method: Literal["translate", "retime"]


@dataclass(frozen=True, kw_only=True)
class ModifyTrajectory(Edit):
    """Changes to the selected agents' histories, applied in this order: waypoints, scale_speed (a factor),
    shift_time (s), rotate (rad, about the current position, counter-clockwise), shift, cross_path_of."""

    op: ClassVar[str] = "modify_trajectory"
    schema: ClassVar[dict] = op_schema(
        "modify_trajectory",
        "change the selected agents' motion; history and derived features recomputed",
        {
            "agents": SELECTOR,
            "shift": point_schema(),
            "rotate": quantity("angle", "about the agent's current position, counter-clockwise"),
            "scale_speed": {
                "anyOf": [
                    {
                        "type": "number",
                        "minimum": 0,
                        "maximum": 100,
                        "description": "a factor of the speed, 0 ... 100",
                    },
                    PARAM_REF,
                ]
            },
            "shift_time": quantity(
                "time",
                "delay in time",
                ": +1 s runs the agent 1 s late, x'(t) = x(t - 1 s); negative runs it early, extrapolated at"
                " constant velocity",
            ),
            "waypoints": WAYPOINTS,
            "cross_path_of": closed(
                {
                    "agent": AGENT_REFERENCE,
                    "at": quantity("time", "when the agent should reach the other's recorded path"),
                    "method": {
                        "enum": ["translate", "retime"],
                        "description": "translate (default): the smallest shift of the whole trajectory that puts"
                        " its constant-velocity extrapolation on the path at `at`; retime: the agent stays on its"
                        " own path (its lane ahead, its recorded positions behind) and its speed changes so that it"
                        " reaches the crossing at `at`",
                    },
                },
                ("agent", "at"),
            ),
        },
        ("agents",),
    )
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

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> ModifyTrajectory:
        """The op of one validated `modify_trajectory` mapping (`Edit.parse`)."""
        if not any(k in spec for k in CHANGE_KEYS):
            raise at.fail(
                (),
                "modify_trajectory needs at least one change",
                expected="shift, rotate, scale_speed, shift_time, waypoints or cross_path_of",
            )
        cross = spec.get("cross_path_of")
        return cls(
            **common,
            agents=selector(spec),
            waypoints=waypoints(spec["waypoints"], at, ("waypoints",)) if "waypoints" in spec else None,
            scale_speed=float(spec["scale_speed"]) if "scale_speed" in spec else None,
            shift_time=at.grid_time(spec, "shift_time") if "shift_time" in spec else None,
            rotate=at.quantity(spec, "rotate", "angle") if "rotate" in spec else None,
            shift=point(spec["shift"], at, ("shift",), default=0.0) if "shift" in spec else None,
            cross_path_of=None
            if cross is None
            else CrossPath(
                str(cross["agent"]),
                future_time(cross, "at", at, ("cross_path_of",)),
                cross.get("method", "translate"),
            ),
        )


@register(ModifyTrajectory)
def modify_trajectory(scene: Scene, edit: ModifyTrajectory, ctx: EditContext) -> Scene:
    chosen = select(scene, edit.agents, ctx, ("agents",))
    changes = edit.changes
    out = scene
    notes: list[str] = []
    for agent in chosen:
        new = _modified(scene, agent, edit, ctx, notes)
        if new is not agent:  # an identity change (shift 0, rotate 0, ...) leaves the agent as it was
            out = replace_agent(out, agent, new)
            ctx.mark_moved(agent.instance_token)
    names = ", ".join("focal" if a is scene.focal else a.instance_token[:12] for a in chosen)
    detail = f" ({'; '.join(notes)})" if notes else ""
    return with_provenance(out, ctx, "modify_trajectory", f"{'+'.join(changes)} on {names}{detail}")


def _modified(
    scene: Scene, agent: AgentState, edit: ModifyTrajectory, ctx: EditContext, notes: list[str]
) -> AgentState:
    """The agent after the changes of a modify_trajectory edit (the same object when nothing changes).

    Shifts, rotations and speed scaling transform the recorded kinematics exactly (a shift keeps speeds,
    accelerations, yaw rates and headings; a rotation turns the headings; a speed scale multiplies speeds and
    accelerations); waypoints, time shifts and retiming recompute them from the new positions."""
    mask = agent.history_mask.copy()
    xy = agent.history[:, :2].copy()
    kinematics = agent.history[:, 2:].copy()  # speed, acceleration, yaw rate
    heading = agent.heading.copy()
    now = agent.position.copy()
    recompute = False
    if edit.waypoints is not None:
        xy, mask = (
            waypoint_positions(scene, edit.waypoints, ctx, ("waypoints",)),
            np.ones(len(TIMES), bool),
        )
        now, recompute = xy[-1], True
    if edit.scale_speed is not None:
        s = edit.scale_speed
        if s != 1.0:
            xy = np.where(mask[:, None], now + s * (xy - now), xy)
            kinematics[:, :2] *= s
            kinematics[:, 2] *= s > 0  # standing still: no turning
    if edit.shift_time is not None:
        dt = edit.shift_time
        if dt != 0.0:
            xy = _time_shifted(agent, xy, mask, dt)
            now, recompute = xy[-1], True
    if edit.rotate is not None and edit.rotate != 0.0:
        xy, heading = _rotated(xy, heading, mask, now, edit.rotate)
    if edit.shift is not None:
        delta = _shift_delta(scene, edit.shift, ctx)
        if np.any(delta != 0.0):
            xy = xy + delta
    if edit.cross_path_of is not None:
        xy, retimed = _crossing_path(scene, agent, xy, mask, edit.cross_path_of, ctx, notes)
        recompute = recompute or retimed
    if recompute:
        heading = headings_from_motion(xy, agent.current_heading, mask)
        history = derived_history(xy, heading, mask)
    else:
        history = np.concatenate(
            [np.where(mask[:, None], xy, 0.0), np.where(mask[:, None], kinematics, 0.0)], axis=1
        )
    if (
        np.array_equal(history, agent.history)
        and np.array_equal(mask, agent.history_mask)
        and np.array_equal(heading, agent.heading)
    ):
        return agent
    attribute = agent.attribute and attribute_of_motion(agent.attribute, agent.category, history, mask)
    return AgentState(
        agent.instance_token, agent.category, agent.node_type, history, mask, heading, agent.size, attribute
    )


def _rotated(
    xy: np.ndarray, heading: np.ndarray, mask: np.ndarray, now: np.ndarray, angle: float
) -> tuple[np.ndarray, np.ndarray]:
    """Positions [5, 2] and headings [5] turned by `angle` rad counter-clockwise about `now` [2]."""
    c, s = math.cos(angle), math.sin(angle)
    d = xy - now
    turned = now + np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], axis=1)
    return turned, np.where(mask, wrap_angle(heading + angle), 0.0)


def _time_shifted(agent: AgentState, xy: np.ndarray, mask: np.ndarray, dt: float) -> np.ndarray:
    """[5, 2] positions of an agent `dt` s later along its own path (constant velocity beyond its ends)."""
    vel = velocity_now(agent)
    valid = np.flatnonzero(mask)
    t_obs = TIMES[valid]
    shifted = TIMES - dt  # the agent is later along its own path: where it was dt earlier
    xy = np.stack([np.interp(shifted, t_obs, xy[valid, k]) for k in range(2)], axis=1)
    xy += np.where(shifted[:, None] > 0, shifted[:, None] * vel, 0.0)  # beyond now: constant velocity
    xy += np.where(shifted[:, None] < t_obs[0], (shifted[:, None] - t_obs[0]) * vel, 0.0)
    return xy


def _shift_delta(scene: Scene, shift: Point, ctx: EditContext) -> np.ndarray:
    """A `shift:` as a focal-frame displacement [2] metres."""
    delta = np.array([shift.x, shift.y])
    if shift.frame != "focal":
        origin, _ = frame_to_focal(scene, shift.frame, np.zeros(2), 0.0, ctx, ("shift", "frame"))
        moved, _ = frame_to_focal(scene, shift.frame, delta, 0.0, ctx, ("shift", "frame"))
        delta = moved - origin
    return delta


def _crossing_path(
    scene: Scene,
    agent: AgentState,
    xy: np.ndarray,
    mask: np.ndarray,
    cross: CrossPath,
    ctx: EditContext,
    notes: list[str],
) -> tuple[np.ndarray, bool]:
    """`cross_path_of`: (the agent's new [5, 2] history positions, whether they were retimed, so the
    kinematics must be derived again)."""
    target_ref = resolve_agent(scene, cross.agent, ctx, ("cross_path_of", "agent"))
    if target_ref is not scene.focal:
        raise ctx.fail(
            ("cross_path_of", "agent"),
            "only the focal agent has a recorded path in a Scene",
            expected="focal",
        )
    if agent is scene.focal:
        raise ctx.fail(("agents",), "the focal agent cannot cross its own path")
    t = cross.at
    if cross.method == "retime":
        xy, speed = _retimed_to_cross(scene, agent, xy, mask, t, ctx)
        notes.append(f"retimed along its own path to {speed:.1f} m/s")
        return xy, True
    vel = (xy[-1] - xy[-2]) / FRAME_S if mask[-1] and mask[-2] else velocity_now(agent)
    if np.hypot(*vel) < 0.3:
        raise ctx.fail(
            ("agents",),
            f"agent {agent.instance_token[:12]} is standing still, so no shift makes it cross",
            suggestion="method: retime, insert_agent with waypoints, or scale_speed first",
        )
    target, _ = point_on_future(scene, t)
    return xy + (target - (xy[-1] + t * vel)), False  # its constant-velocity position at t lands on the path


CROSS_SEARCH_M = 80.0  # how far ahead along its own path an agent may meet the focal agent's path


def _retimed_to_cross(
    scene: Scene, agent: AgentState, xy: np.ndarray, mask: np.ndarray, t: float, ctx: EditContext
) -> tuple[np.ndarray, float]:
    """History positions [5, 2] of `agent` moving at the constant speed along its own path (its lane ahead,
    its recorded positions behind) that brings it from where it is now to the first point where that path
    crosses the focal agent's recorded path, at time t; and that speed (m/s)."""
    valid = np.flatnonzero(mask)
    now = xy[valid[-1]]
    heading = agent.current_heading
    lane = lane_polyline(scene, now, heading, CROSS_SEARCH_M, forward=True)
    if lane is not None and len(lane) > 1:
        ahead = np.concatenate([now[None], lane[:, :2]])
    else:  # no lane under it (a pedestrian, say): straight on along its heading
        ahead = now + np.outer(np.linspace(0.0, CROSS_SEARCH_M, 81), _dir(heading))
    keep = np.concatenate([[True], np.hypot(*np.diff(ahead, axis=0).T) > 1e-6])
    own = shapely.LineString(ahead[keep])  # no zero-length segment (the lane may start where the agent is)
    focal_path = shapely.LineString(np.concatenate([np.zeros((1, 2)), scene.focal.future]))
    crossing = own.intersection(focal_path)
    name = agent.instance_token[:12]
    if crossing.is_empty:
        raise ctx.fail(
            ("cross_path_of",),
            f"the path of {name} ahead ({'its lane' if lane is not None else 'straight on'}, "
            f"{CROSS_SEARCH_M:g} m) never crosses the focal agent's recorded path",
            suggestion="method: translate (moves the agent onto the path), or another agent",
        )
    distance = min(own.project(shapely.Point(p)) for p in shapely.get_coordinates(crossing))
    speed = distance / t
    past = xy[valid][::-1]  # now first, then back in time along its recorded positions
    if len(past) >= 2 and np.hypot(*(past[-1] - past[-2])) > 1e-3:
        back = (past[-1] - past[-2]) / np.hypot(*(past[-1] - past[-2]))
    else:
        back = -_dir(heading)
    behind = np.concatenate([past, past[-1] + np.outer(np.linspace(1.0, 200.0, 200), back)])
    s = arclength(behind)
    walked = speed * -TIMES  # metres behind "now" at each history time
    out = np.stack([np.interp(walked, s, behind[:, 0]), np.interp(walked, s, behind[:, 1])], axis=1)
    return out, speed
