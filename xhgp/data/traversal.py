"""Ground-truth lane-graph traversal of the focal agent, for behaviour cloning (PGP's labels).

Computed from the recorded 6 s future only (the reference code once used 300 s by mistake). The future is
densified (x10), each point is assigned to the lane node it most plausibly lies on, and the visited nodes and
the edges walked between them are recorded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from xhgp.constants import wrap_angle
from xhgp.data.scene import LaneNode, Traversal


@dataclass(frozen=True)
class TraversalSettings:
    init_distance_m: float = 3.0
    init_yaw_rad: float = math.pi / 4
    assign_distance_m: float = 5.0
    assign_yaw_rad: float = math.pi / 3
    reassign_distance_m: float = 1.5
    densify: int = 10
    max_nodes: int = 15
    pad_m: float = 10.0


DEFAULT_TRAVERSAL = TraversalSettings()
NEAR_M = 20.0  # beyond every radius above: a pose farther than this from a point never decides its node


def _angle_diff(a: np.ndarray, b: np.ndarray | float) -> np.ndarray:
    return np.abs(wrap_angle(a - b))


def _pose_table(lanes: tuple[LaneNode, ...]) -> tuple[np.ndarray, np.ndarray]:
    """All poses [P, 3] and the node index of each [P]."""
    if not lanes:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    poses = np.concatenate([n.poses for n in lanes])
    owner = np.concatenate([np.full(len(n.poses), i) for i, n in enumerate(lanes)])
    return poses, owner


def _best_node(dist: np.ndarray, yaw_ok: np.ndarray, owner: np.ndarray, radius: float) -> int:
    """Nearest node among poses within `radius` with a compatible yaw, else the nearest node overall."""
    ok = yaw_ok & (dist <= radius)
    pool = np.flatnonzero(ok) if ok.any() else np.arange(len(dist))
    return int(owner[pool[np.argmin(dist[pool])]])


def initial_nodes(
    lanes: tuple[LaneNode, ...], settings: TraversalSettings = DEFAULT_TRAVERSAL
) -> tuple[int, ...]:
    """Nodes within 3 m of the focal agent with a pose heading within pi/4 of its own, else the nearest."""
    poses, owner = _pose_table(lanes)
    if len(poses) == 0:
        return ()
    dist = np.hypot(poses[:, 0], poses[:, 1])
    ok = (dist <= settings.init_distance_m) & (_angle_diff(poses[:, 2], 0.0) <= settings.init_yaw_rad)
    if ok.any():
        return tuple(sorted({lanes[i].node_id for i in owner[ok]}))
    return (lanes[int(owner[np.argmin(dist)])].node_id,)


def ground_truth_traversal(
    lanes: tuple[LaneNode, ...],
    future: np.ndarray,
    extent: tuple[float, float, float, float],
    settings: TraversalSettings = DEFAULT_TRAVERSAL,
) -> Traversal:
    """Visited nodes and walked edges along `future` ([12, 2] agent frame) over `lanes`."""
    init = initial_nodes(lanes, settings)
    if not lanes:
        return Traversal((), (), ())
    poses, owner = _pose_table(lanes)
    path = np.concatenate([np.zeros((1, 2)), np.asarray(future, dtype=np.float64)])
    t = np.linspace(0.0, len(path) - 1, (len(path) - 1) * settings.densify + 1)
    points = np.stack([np.interp(t, np.arange(len(path)), path[:, k]) for k in range(2)], axis=1)
    step = np.diff(points, axis=0, append=points[-1:] + (points[-1:] - points[-2:-1]))
    moving = np.hypot(step[:, 0], step[:, 1]) > 1e-6
    yaw = np.where(moving, np.arctan2(-step[:, 0], step[:, 1]), 0.0)
    # Only poses near the path can be within the assignment radii; the rest matter only for a point with no
    # pose within NEAR_M at all, which then takes the nearest pose of the whole Scene (as before).
    lo, hi = points.min(0) - NEAR_M, points.max(0) + NEAR_M
    columns = np.flatnonzero(
        (poses[:, 0] >= lo[0]) & (poses[:, 0] <= hi[0]) & (poses[:, 1] >= lo[1]) & (poses[:, 1] <= hi[1])
    )
    near, near_owner = poses[columns], owner[columns]
    dist = np.hypot(points[:, None, 0] - near[None, :, 0], points[:, None, 1] - near[None, :, 1])  # [T, C]
    yaw_ok = _angle_diff(near[None, :, 2], yaw[:, None]) <= settings.assign_yaw_rad
    node_columns = [np.flatnonzero(near_owner == i) for i in range(len(lanes))]

    def best(k: int) -> int:
        if len(columns) and dist[k].min() <= NEAR_M:
            return _best_node(dist[k], yaw_ok[k], near_owner, settings.assign_distance_m)
        d = np.hypot(points[k, 0] - poses[:, 0], points[k, 1] - poses[:, 1])
        ok = _angle_diff(poses[:, 2], yaw[k]) <= settings.assign_yaw_rad
        return _best_node(d, ok, owner, settings.assign_distance_m)

    x_min, x_max, y_min, y_max = extent
    pad = settings.pad_m
    linked = {(n.node_id, s) for n in lanes for s in n.successors} | {
        (n.node_id, p) for n in lanes for p in n.proximal
    }
    node_id = [n.node_id for n in lanes]
    current = best(0)
    sequence, edges = [node_id[current]], []
    for k in range(1, len(points)):
        x, y = points[k]
        if not (x_min - pad <= x <= x_max + pad and y_min - pad <= y <= y_max + pad):
            break
        own = node_columns[current]
        if len(own) and dist[k][own].min() < settings.reassign_distance_m:
            continue
        new = best(k)
        if new == current:
            continue
        if (node_id[current], node_id[new]) in linked:
            edges.append((node_id[current], node_id[new]))
        current = new
        sequence.append(node_id[new])
        if len(sequence) >= settings.max_nodes:
            break
    return Traversal(init, tuple(sequence), tuple(edges))
