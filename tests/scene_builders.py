"""Tiny hand-built Scenes whose graphs are known exactly (no dataset needed)."""

from __future__ import annotations

import math

import numpy as np

from xhgp.data.scene import AgentState, FocalAgent, LaneNode, Scene, Traversal, node_type_of

CAR = (1.9, 4.6, 1.6)
PERSON = (0.67, 0.72, 1.76)


def lane(
    node_id: int, start, end, successors=(), proximal=(), token: str = "", spacing: float = 1.0
) -> LaneNode:
    """A straight lane node from `start` to `end` (agent frame), poses every `spacing` metres (<= 20)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.hypot(*(end - start)))
    n = min(20, round(length / spacing) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    xy = start + t * (end - start)
    d = end - start
    yaw = math.atan2(-d[0], d[1])  # Scene yaw: 0 along +y, positive to the left
    poses = np.concatenate([xy, np.full((n, 1), yaw)], axis=1)
    return LaneNode(
        node_id, token or f"lane{node_id}", poses, np.zeros((n, 4), bool), tuple(successors), tuple(proximal)
    )


def agent(
    token: str, x: float, y: float, category: str = "vehicle.car", speed: float = 0.0, heading: float = 0.0
) -> AgentState:
    """An agent at (x, y) now, driving at `speed` along `heading` for the past 2 s."""
    fwd = np.array([-math.sin(heading), math.cos(heading)])
    t = np.arange(-4, 1) * 0.5
    xy = np.array([x, y]) + t[:, None] * speed * fwd
    history = np.zeros((5, 5))
    history[:, :2] = xy
    history[:, 2] = speed
    node_type = node_type_of(category)
    return AgentState(
        token,
        category,
        node_type,
        history,
        np.ones(5, bool),
        np.full(5, heading),
        PERSON if node_type == "pedestrian" else CAR,
    )


def focal(speed: float = 5.0, future=None) -> FocalAgent:
    base = agent("focal", 0.0, 0.0, speed=speed)
    if future is None:
        future = np.stack([np.zeros(12), speed * 0.5 * np.arange(1, 13)], axis=1)
    return FocalAgent(
        base.instance_token,
        base.category,
        base.node_type,
        base.history,
        base.history_mask,
        base.heading,
        base.size,
        future=np.asarray(future, float),
        translation=(100.0, 200.0),
        rotation=(math.cos(0.3), 0.0, 0.0, math.sin(0.3)),
    )


def scene(lanes=(), agents=(), focal_agent=None, traversal=None) -> Scene:
    return Scene(
        "focal",
        "sample",
        "singapore-onenorth",
        focal_agent or focal(),
        tuple(agents),
        tuple(lanes),
        traversal or Traversal((), (), ()),
    )


def straight_road() -> Scene:
    """Three 20 m nodes in a row along +y from y = -10: 0 -> 1 -> 2."""
    lanes = [
        lane(0, (0, -10), (0, 9), successors=(1,)),
        lane(1, (0, 10), (0, 29), successors=(2,)),
        lane(2, (0, 30), (0, 49)),
    ]
    return scene(lanes)


def t_junction() -> Scene:
    """An approach (0) ending at y = 20, a right-turn connector (1) to the eastbound road (2), a left-turn
    connector (3) to the westbound road (4)."""
    lanes = [
        lane(0, (0, 0), (0, 19), successors=(1, 3)),
        lane(1, (0, 20), (8, 28), successors=(2,)),
        lane(2, (9, 28), (28, 28)),
        lane(3, (0, 20), (-8, 32), successors=(4,)),
        lane(4, (-9, 32), (-28, 32)),
    ]
    return scene(lanes)
