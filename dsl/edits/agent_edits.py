"""Edits of agents: `insert_agent`, `remove_agents`, `modify_trajectory` (with `cross_path_of`).

Histories are rebuilt from positions so speed, acceleration and yaw rate stay consistent (dsl.kinematics).
Other agents have no recorded future in a Scene: where an edit needs one (cross_path_of, shift_time) the
agent is extrapolated at its current velocity, which is also what the model can infer from its history.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import shapely

from dsl.context import EditContext
from dsl.edit_ops import (
    ConstantSpeed,
    CrossPath,
    InsertAgent,
    ModifyTrajectory,
    Point,
    RemoveAgents,
    Stopped,
    ThroughWaypoints,
    Waypoint,
)
from dsl.edits.registry import register, with_provenance
from dsl.kinematics import derived_history, headings_from_motion
from dsl.placement import _dir, arclength, frame_to_focal, lane_polyline, place, point_on_future, walk_lanes
from dsl.selectors import resolve_agent, select
from xhgp.constants import FRAME_S, history_times, wrap_angle
from xhgp.data.scene import AgentState, Scene, node_type_of

TIMES = history_times()  # history frame times, s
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


def _state(
    token: str,
    category: str,
    xy: np.ndarray,
    heading: np.ndarray,
    size: tuple[float, float, float],
    mask: np.ndarray | None = None,
) -> AgentState:
    mask = np.ones(len(xy), bool) if mask is None else mask
    node_type = node_type_of(category)
    return AgentState(
        token,
        category,
        node_type,
        derived_history(xy, heading, mask),
        mask,
        np.where(mask, heading, 0.0),
        size,
    )


def _velocity(agent: AgentState) -> np.ndarray:
    """Current velocity [2] m/s from the last two observed frames (0 if there are not two)."""
    valid = np.flatnonzero(agent.history_mask)
    if len(valid) < 2:
        return np.zeros(2)
    a, b = valid[-2], valid[-1]
    return (agent.history[b, :2] - agent.history[a, :2]) / ((b - a) * FRAME_S)


def _replace(scene: Scene, old: AgentState, new: AgentState) -> Scene:
    if old is scene.focal:
        fields = {k: getattr(new, k) for k in ("history", "history_mask", "heading")}
        return replace(scene, focal=replace(scene.focal, **fields))
    return replace(scene, agents=tuple(new if a is old else a for a in scene.agents))


def _waypoint_positions(
    scene: Scene, waypoints: tuple[Waypoint, ...], ctx: EditContext, rel: tuple
) -> np.ndarray:
    """[5, 2] focal-frame positions at the history times, interpolated between the waypoints (whose times
    differ and cover the history: checked when the edit was parsed)."""
    ts, xs = [], []
    for i, wp in enumerate(waypoints):
        xy, _ = frame_to_focal(scene, wp.frame, np.array([wp.x, wp.y]), 0.0, ctx, (*rel, i, "frame"))
        ts.append(wp.t)
        xs.append(xy)
    order = np.argsort(ts)
    ts, xs = np.asarray(ts)[order], np.asarray(xs)[order]
    return np.stack([np.interp(TIMES, ts, xs[:, 0]), np.interp(TIMES, ts, xs[:, 1])], axis=1)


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
        xy = _waypoint_positions(scene, motion.waypoints, ctx, ("motion", "waypoints"))
        xy = xy - xy[-1] + pos  # the placement says where it is now
    else:
        src = resolve_agent(scene, motion.agent, ctx, ("motion", "copy_of", "agent"))
        shift = np.array([motion.shift.x, motion.shift.y])
        xy = src.history[:, :2] - src.position + pos + shift
    headings = headings_from_motion(xy, heading)
    headings[-1] = heading if isinstance(motion, Stopped) else headings[-1]
    agent = _state(token, category, xy, headings, size)
    ctx.mark_moved(token)
    out = replace(scene, agents=(*scene.agents, agent))
    return with_provenance(
        out,
        ctx,
        "insert_agent",
        f"{category} {token!r} at ({pos[0]:.1f}, {pos[1]:.1f}) m, "
        f"heading {math.degrees(heading):.0f} deg, {motion.key}",
    )


@register(RemoveAgents)
def remove_agents(scene: Scene, edit: RemoveAgents, ctx: EditContext) -> Scene:
    chosen = select(scene, edit.agents, ctx, ("agents",), allow_focal=False)
    ids = {id(a) for a in chosen}
    out = replace(scene, agents=tuple(a for a in scene.agents if id(a) not in ids))
    names = ", ".join(a.instance_token[:12] for a in chosen) or "none"
    return with_provenance(out, ctx, "remove_agents", f"removed {len(chosen)}: {names}")


@register(ModifyTrajectory)
def modify_trajectory(scene: Scene, edit: ModifyTrajectory, ctx: EditContext) -> Scene:
    chosen = select(scene, edit.agents, ctx, ("agents",))
    changes = edit.changes
    out = scene
    notes: list[str] = []
    for agent in chosen:
        new = _modified(scene, agent, edit, ctx, notes)
        if new is not agent:  # an identity change (shift 0, rotate 0, ...) leaves the agent as it was
            out = _replace(out, agent, new)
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
            _waypoint_positions(scene, edit.waypoints, ctx, ("waypoints",)),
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
    if edit.rotate is not None:
        a = edit.rotate
        if a != 0.0:
            c, s_ = math.cos(a), math.sin(a)
            d = xy - now
            xy = now + np.stack([c * d[:, 0] - s_ * d[:, 1], s_ * d[:, 0] + c * d[:, 1]], axis=1)
            heading = np.where(mask, wrap_angle(heading + a), 0.0)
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
    return AgentState(
        agent.instance_token, agent.category, agent.node_type, history, mask, heading, agent.size
    )


def _time_shifted(agent: AgentState, xy: np.ndarray, mask: np.ndarray, dt: float) -> np.ndarray:
    """[5, 2] positions of an agent `dt` s later along its own path (constant velocity beyond its ends)."""
    vel = _velocity(agent)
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
    vel = (xy[-1] - xy[-2]) / FRAME_S if mask[-1] and mask[-2] else _velocity(agent)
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
