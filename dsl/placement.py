"""Where an inserted agent stands now (focal frame position and Scene heading), from a placement spec.

Absolute: `at: {x, y, yaw, frame}` with frame `focal` (default), `global` or `agent:<id>`. Relative:
`ahead_of` / `behind: {agent, distance, along: lane | straight}` (along the lane graph by default: the walk
follows the focal agent's recorded path where it can, else the straightest successor), `on_path_of:
{agent, at}` (a point of that agent's recorded future; focal only, other agents have no recorded future in
a Scene), `on_crosswalk: {agent, within, from}` (where the agent's lane ahead crosses the first pedestrian
crossing, facing across the road). `lateral_offset` then moves it sideways (+ left).
"""

from __future__ import annotations

import math

import numpy as np

from dsl.context import EditContext
from dsl.edit_ops import AtPose, OnCrosswalk, OnPathOf, Placement
from dsl.selectors import lane_nodes_at, predecessors, resolve_agent
from xhgp.constants import FRAME_S
from xhgp.data.scene import Scene

FUTURE_DT = FRAME_S
ON_CROSSWALK_M = 0.75  # a lane point this close to a pose flagged ped_crossing is on the crosswalk


def _dir(yaw: float) -> np.ndarray:
    return np.array([-math.sin(yaw), math.cos(yaw)])


def frame_to_focal(
    scene: Scene, frame: str, xy: np.ndarray, yaw: float, ctx: EditContext, rel: tuple
) -> tuple[np.ndarray, float]:
    """A pose given in `frame` as (focal-frame position, Scene heading)."""
    if frame == "focal":
        return xy, yaw
    if frame == "global":
        return scene.to_local(xy), yaw - scene.focal.global_yaw + math.pi / 2
    ref = resolve_agent(scene, frame.split(":", 1)[1], ctx, rel)
    h = ref.current_heading  # the agent's frame: origin at it, +y its heading, +x its right
    fwd, right = _dir(h), -np.array([-_dir(h)[1], _dir(h)[0]])
    return ref.position + xy[0] * right + xy[1] * fwd, h + yaw


def point_on_future(scene: Scene, t: float) -> tuple[np.ndarray, float]:
    """Position and heading on the focal agent's recorded future at time t (0 < t <= 6 s)."""
    path = np.concatenate([np.zeros((1, 2)), scene.focal.future])
    times = np.arange(len(path)) * FUTURE_DT
    xy = np.array([np.interp(t, times, path[:, 0]), np.interp(t, times, path[:, 1])])
    k = min(int(t / FUTURE_DT), len(path) - 2)
    d = path[k + 1] - path[k]
    yaw = math.atan2(-d[0], d[1]) if np.hypot(*d) > 1e-3 else scene.focal.current_heading
    return xy, yaw


def lane_polyline(
    scene: Scene, start_xy: np.ndarray, start_yaw: float, length: float, forward: bool
) -> np.ndarray | None:
    """Poses [n, 3] along the lane graph from the node under (start_xy, start_yaw), at least `length` metres
    where the graph goes that far (following the focal agent's recorded path where it can, else the
    straightest successor / predecessor), starting at the pose nearest start_xy; None when no lane is under it."""
    nodes = lane_nodes_at(scene, start_xy, start_yaw)
    if not nodes:
        return None
    on_path = set(scene.traversal.node_sequence)
    node = scene.lanes[
        min(nodes, key=lambda i: np.min(np.hypot(*(scene.lanes[i].poses[:, :2] - start_xy).T)))
    ]
    preds = predecessors(scene)
    poses = node.poses
    k = int(np.argmin(np.hypot(*(poses[:, :2] - start_xy).T)))
    start = _projection(poses, k, start_xy)  # distances count from the agent, not from the nearest 1 m pose
    point, f = start
    rest = poses[math.floor(f) + 1 :] if forward else poses[: math.ceil(f)][::-1]
    path = [np.concatenate([point[None], rest])]
    for _ in range(20):
        nxt = node.successors if forward else preds.get(node.node_id, [])
        if not nxt:
            break
        heading = path[-1][-1, 2]
        node = scene.lanes[
            min(
                nxt,
                key=lambda i: (
                    i not in on_path,
                    abs(
                        math.remainder((scene.lanes[i].poses[0 if forward else -1, 2]) - heading, 2 * math.pi)
                    ),
                ),
            )
        ]
        path.append(node.poses if forward else node.poses[::-1])
        if sum(len(p) for p in path) > length + 25:
            break
    return np.concatenate(path)


def _projection(poses: np.ndarray, k: int, xy: np.ndarray) -> tuple[np.ndarray, float]:
    """The point of the polyline `poses` nearest `xy` on the segments around pose k: (pose [3] there, its
    fractional index along the poses)."""
    best = (poses[k].copy(), float(k))
    best_d = float(np.hypot(*(poses[k, :2] - xy)))
    for a in (k - 1, k):
        if a < 0 or a + 1 >= len(poses):
            continue
        p, q = poses[a, :2], poses[a + 1, :2]
        seg = q - p
        length2 = float(seg @ seg)
        if length2 < 1e-12:
            continue
        u = float(np.clip((xy - p) @ seg / length2, 0.0, 1.0))
        point = p + u * seg
        d = float(np.hypot(*(point - xy)))
        if d < best_d:
            best = (np.array([point[0], point[1], poses[a, 2]]), a + u)
            best_d = d
    return best


def arclength(xy: np.ndarray) -> np.ndarray:
    """[n] cumulative distance along a polyline [n, 2], from 0."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def walk_lanes(
    scene: Scene, start_xy: np.ndarray, start_yaw: float, distance: float, forward: bool
) -> tuple[np.ndarray, float] | None:
    """(position, lane heading) `distance` metres along the lane graph from the node under (start_xy,
    start_yaw), or None when there is no lane there or it ends sooner."""
    pts = lane_polyline(scene, start_xy, start_yaw, distance, forward)
    if pts is None:
        return None
    s = arclength(pts[:, :2])
    if s[-1] < distance:
        return None
    xy = np.array([np.interp(distance, s, pts[:, 0]), np.interp(distance, s, pts[:, 1])])
    j = min(int(np.searchsorted(s, distance)), len(pts) - 1)
    yaw = float(pts[j, 2])  # lane direction, also when walking backwards
    return xy, yaw


def place(scene: Scene, placement: Placement, ctx: EditContext) -> tuple[np.ndarray, float]:
    """(position [2] focal frame, heading) of an inserted agent's placement; problems at `ctx.path +
    ('placement', ...)`."""
    rel: tuple = ("placement",)
    where = placement.where
    if isinstance(where, AtPose):
        xy = np.array([where.x, where.y])
        pos, heading = frame_to_focal(scene, where.frame, xy, where.yaw, ctx, (*rel, "at", "frame"))
    elif isinstance(where, OnPathOf):
        if resolve_agent(scene, where.agent, ctx, (*rel, "on_path_of", "agent")) is not scene.focal:
            raise ctx.fail(
                (*rel, "on_path_of", "agent"),
                "only the focal agent has a recorded future in a Scene",
                expected="focal",
                found=where.agent,
            )
        pos, heading = point_on_future(scene, where.at)
    elif isinstance(where, OnCrosswalk):
        pos, heading = _on_crosswalk(scene, where, ctx, (*rel, "on_crosswalk"))
    else:
        ref = resolve_agent(scene, where.agent, ctx, (*rel, where.key, "agent"))
        d, forward = where.distance, where.forward
        if where.along == "lane":
            walked = walk_lanes(scene, ref.position, ref.current_heading, d, forward)
            if walked is None:
                raise ctx.fail(
                    (*rel, where.key),
                    f"no lane continues {d:.1f} m {'ahead of' if forward else 'behind'} {where.agent}",
                    suggestion="along: straight, or a shorter distance",
                )
            pos, heading = walked
        else:
            pos = ref.position + (d if forward else -d) * _dir(ref.current_heading)
            heading = ref.current_heading
    left = np.array([-_dir(heading)[1], _dir(heading)[0]])
    return pos + placement.lateral_offset * left, float(math.remainder(heading, 2 * math.pi))


def _on_crosswalk(scene: Scene, where: OnCrosswalk, ctx: EditContext, rel: tuple) -> tuple[np.ndarray, float]:
    """Where the agent's lane walk ahead first meets a lane pose flagged ped_crossing (within `within`),
    and a heading across the lane there, from the `side` given (default right) to the other."""
    ref = resolve_agent(scene, where.agent, ctx, (*rel, "agent"))
    within = where.within
    flagged = [n.poses[n.flags[:, 2], :2] for n in scene.lanes if len(n.poses) and n.flags[:, 2].any()]
    pts = lane_polyline(scene, ref.position, ref.current_heading, within, forward=True)
    if pts is not None and flagged:
        crossing = np.concatenate(flagged)
        s = arclength(pts[:, :2])
        near = np.min(np.hypot(*(pts[:, None, :2] - crossing[None]).transpose(2, 0, 1)), axis=1)
        hits = np.flatnonzero((near <= ON_CROSSWALK_M) & (s <= within))
        if len(hits):
            point = pts[hits[0]]
            side = 1.0 if where.side == "right" else -1.0  # from the right: facing left (+90 deg)
            return point[:2].copy(), float(point[2]) + side * math.pi / 2
    raise ctx.fail(
        rel,
        f"no pedestrian crossing on the lanes within {within:.0f} m ahead of {where.agent}",
        suggestion="a larger `within`, or a sample that approaches a junction",
    )
