"""What the agent edits share: an agent's state rebuilt from positions (speed, acceleration and yaw rate kept
consistent, dsl.kinematics), its velocity now, a Scene with one agent replaced, and positions through
waypoints at the history times."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dsl.context import EditContext
from dsl.edit_ops import Waypoint
from dsl.kinematics import derived_history
from dsl.placement import frame_to_focal
from xhgp.constants import FRAME_S, history_times
from xhgp.data.agent_attributes import MOVING_NOW_MPS, UNKNOWN, attribute_after_motion
from xhgp.data.scene import AgentState, Scene, node_type_of

TIMES = history_times()  # history frame times, s


def agent_state(
    token: str,
    category: str,
    xy: np.ndarray,
    heading: np.ndarray,
    size: tuple[float, float, float],
    mask: np.ndarray | None = None,
    attribute: str | None = None,
) -> AgentState:
    """An agent of `category` at positions xy [5, 2] with headings [5] (rad), its kinematics derived;
    attribute None: the one its motion now gives (`attribute_after_motion`)."""
    mask = np.ones(len(xy), bool) if mask is None else mask
    node_type = node_type_of(category)
    history = derived_history(xy, heading, mask)
    if attribute is None:
        attribute = attribute_of_motion(UNKNOWN, category, history, mask)
    return AgentState(
        token, category, node_type, history, mask, np.where(mask, heading, 0.0), size, attribute
    )


def attribute_of_motion(attribute: str, category: str, history: np.ndarray, mask: np.ndarray) -> str:
    """`attribute_after_motion` for an agent an edit made or rebuilt with this history [5, 5] (mask [5]): it
    moves now when observed now faster than MOVING_NOW_MPS."""
    moving = bool(mask[-1] and history[-1, 2] > MOVING_NOW_MPS)
    return attribute_after_motion(attribute, category, moving)


def velocity_now(agent: AgentState) -> np.ndarray:
    """Current velocity [2] m/s from the last two observed frames (0 if there are not two)."""
    valid = np.flatnonzero(agent.history_mask)
    if len(valid) < 2:
        return np.zeros(2)
    a, b = valid[-2], valid[-1]
    return (agent.history[b, :2] - agent.history[a, :2]) / ((b - a) * FRAME_S)


def replace_agent(scene: Scene, old: AgentState, new: AgentState) -> Scene:
    """`scene` with `old` (an agent, or the focal agent: its history only) replaced by `new`."""
    if old is scene.focal:
        fields = {k: getattr(new, k) for k in ("history", "history_mask", "heading")}
        return replace(scene, focal=replace(scene.focal, **fields))
    return replace(scene, agents=tuple(new if a is old else a for a in scene.agents))


def waypoint_positions(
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
