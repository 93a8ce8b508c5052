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
