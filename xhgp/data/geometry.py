"""Box geometry of agents in the agent frame (data layer: figures, plausibility checks and the runner share
it, and importing it pulls in no plotting library)."""

from __future__ import annotations

import numpy as np

from xhgp.data.scene import AgentState


def direction(yaw: float | np.ndarray) -> np.ndarray:
    """Unit vectors [..., 2] of Scene yaws (0 = +y, positive to the left)."""
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([-np.sin(yaw), np.cos(yaw)], axis=-1)


def agent_box_at(position: np.ndarray, heading: float, size: tuple[float, float, float]) -> np.ndarray:
    """[4, 2] corners (m, agent frame) of a box of `size` (width, length, height) at `position` heading
    `heading` (Scene yaw)."""
    width, length = size[0], size[1]
    fwd = direction(heading)
    left = np.array([-fwd[1], fwd[0]])
    c = np.asarray(position, dtype=float)
    return np.array(
        [
            c + fwd * length / 2 + left * width / 2,
            c + fwd * length / 2 - left * width / 2,
            c - fwd * length / 2 - left * width / 2,
            c - fwd * length / 2 + left * width / 2,
        ]
    )


def agent_box(agent: AgentState) -> np.ndarray:
    """[4, 2] corners of the agent's box now, agent frame."""
    return agent_box_at(agent.position, agent.current_heading, agent.size)


def agent_boxes(agents: list[AgentState] | tuple[AgentState, ...]) -> np.ndarray:
    """[N, 4, 2] corners of each agent's box now, agent frame (the same numbers as `agent_box`, at once)."""
    if not agents:
        return np.zeros((0, 4, 2))
    c = np.array([a.position for a in agents], dtype=float)[:, None, :]
    fwd = direction(np.array([a.current_heading for a in agents], dtype=float))[:, None, :]
    left = np.stack([-fwd[..., 1], fwd[..., 0]], axis=-1)
    sizes = np.array([a.size[:2] for a in agents], dtype=float)
    half_w, half_l = (sizes[:, 0] / 2)[:, None, None], (sizes[:, 1] / 2)[:, None, None]
    along = np.array([1.0, 1.0, -1.0, -1.0])[None, :, None]
    across = np.array([1.0, -1.0, -1.0, 1.0])[None, :, None]
    return c + along * (fwd * half_l) + across * (left * half_w)
