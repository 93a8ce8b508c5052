"""Lane nodes filled in where lost ones left a gap (`model.fill_lane_gaps`, with `bridge_lane_gaps_m`).

A bridge (`lane_gaps.gap_bridges`) lets a traversal cross a lost node, but the path it gives has a hole: a
chord of up to two lost nodes' length with no node on it, which a model trained on complete maps never saw
(the policy and the trajectory network read the path's nodes, and a car standing on the chord is on no node).
Here each bridge is replaced by the nodes it skipped, as the perception might have seen them: poses every
metre along the cubic Hermite curve from the dead end's last pose to the far node's first pose (tangents along
both headings, so a gap on a bend bends), in nodes of at most 20 poses, with no stop line, crossing or light
flag (what stood there is not known), `succ`-chained from the dead end to the far node, no `prox` edge.

The filled nodes are lane nodes of the Scene as well as of the graph (`LaneNode`s with the stable key
`gap:<dead end's key>><far node's key>:<piece>`, appended after the Scene's own), so a prediction names them
like any node and its start nodes are recomputed with the labels' own rule (a car standing in the gap starts
on the node filled there). A graph-level edit's graph (`drop_edges`, an explanation's masks) is extended with
the same nodes and edges, the rest of it as it was. Only where a bridge is found; a complete map rarely has
one (`benchmarks/investigations/lane_gaps.py` counts them). With `lost_start` (`fill_lost_start`) a focal car
on no lane node that fits it - its own connector lost under it - also gets a node from where it stands
(its first pose the car's) along the turn to the node a turn from its pose reaches (`lane_gaps.turn_targets`),
keyed `gap:start><that node's key>:<piece>`; the labels' rule then starts it there as well. One pass: the gaps
the map's own nodes leave are filled (a lost start may lead into a filled node), and a dead end that then
turns onto a filled node is joined by the model's bridges (`XHGP.prepared`), not filled again.

Inference only: training's augmentation drops lanes from packed batches, where only the bridges apply
(`training.train` refuses a config that fills).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch
from torch_geometric.data import HeteroData

from xhgp.constants import wrap_angle
from xhgp.data.scene import LaneNode, Scene
from xhgp.data.traversal import DEFAULT_TRAVERSAL, initial_nodes
from xhgp.graph import build_heterograph
from xhgp.graph_schema import LANE, LANE_SHAPE, SUCC, V2L
from xhgp.model.lane_gaps import gap_bridges, graph_lane_poses, turn_targets

FILL_SPACING_M = 1.0  # the poses of a real lane node are 1 m apart
FILL_KEY_PREFIX = "gap:"
_CURVE_SAMPLES = 200
LOST_START_YAW_RAD = float(np.radians(20.0))


def _forward(yaw: float) -> np.ndarray:
    return np.array([-np.sin(yaw), np.cos(yaw)])  # heading 0 along +y, positive to the left


def gap_poses(end: np.ndarray, start: np.ndarray) -> np.ndarray:
    """[P, 3] (x, y metres, yaw radians, agent frame) the poses strictly between a dead end's last pose `end`
    [3] and the far node's first pose `start` [3], about `FILL_SPACING_M` apart along the Hermite curve."""
    chord = float(np.hypot(*(start[:2] - end[:2])))
    s = np.linspace(0.0, 1.0, _CURVE_SAMPLES)[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    curve = (
        h00 * end[:2] + h10 * chord * _forward(end[2]) + h01 * start[:2] + h11 * chord * _forward(start[2])
    )  # [C, 2]
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(curve, axis=0).T))])
    steps = max(round(float(arc[-1]) / FILL_SPACING_M), 2)
    at = arc[-1] * np.arange(1, steps) / steps  # interior arc lengths
    x, y = np.interp(at, arc, curve[:, 0]), np.interp(at, arc, curve[:, 1])
    ahead = np.minimum(at + 0.1, arc[-1])
    behind = np.maximum(at - 0.1, 0.0)
    dx = np.interp(ahead, arc, curve[:, 0]) - np.interp(behind, arc, curve[:, 0])
    dy = np.interp(ahead, arc, curve[:, 1]) - np.interp(behind, arc, curve[:, 1])
    return np.stack([x, y, np.arctan2(-dx, dy)], 1)


def filled_scene(
    scene: Scene, graph: HeteroData, max_gap_m: float, turns: bool = False, lost_start: bool = False
) -> Scene:
    """`scene` with the gaps its `graph` (one graph, the Scene's own or a graph-level edit of it) bridges
    filled with lane nodes (module docstring), and with `lost_start` a focal car left on no lane node given
    one from where it stands to the node a turn from its pose reaches; `scene` itself when nothing applies."""
    bridges = gap_bridges(graph, max_gap_m, turns).T.tolist()
    if not bridges:
        start = _lost_start(*graph_lane_poses(graph)) if lost_start else None
        if start is None:
            return scene
    lanes = list(scene.lanes)  # graph order; `bridges` index it
    successors = {n.node_id: list(n.successors) for n in lanes}
    next_id = max(successors) + 1
    fills: list[LaneNode] = []
    for end, far in bridges:
        before, after = lanes[end], lanes[far]
        poses = gap_poses(before.poses[-1], after.poses[0])
        token = f"{FILL_KEY_PREFIX}{before.key}>{after.key}"
        successors[before.node_id].append(next_id)
        chain = _chain(poses, token, next_id, after.node_id)
        fills += chain
        next_id += len(chain)
    kept = tuple(replace(n, successors=tuple(successors[n.node_id])) for n in lanes)
    new_lanes = kept + tuple(fills)
    if bridges:  # the gaps' own nodes may carry the car
        start = _lost_start(*_lane_poses(new_lanes)) if lost_start else None
    if start is not None:  # from the car's own pose, so that it stands on the node's first pose
        target = new_lanes[start]
        poses = np.concatenate([np.zeros((1, 3)), gap_poses(np.zeros(3), target.poses[0])])
        new_lanes += _chain(poses, f"{FILL_KEY_PREFIX}start>{target.key}", next_id, target.node_id)
    traversal = replace(scene.traversal, initial_nodes=initial_nodes(new_lanes))
    return replace(scene, lanes=new_lanes, traversal=traversal)


def _chain(poses: np.ndarray, token: str, first_id: int, successor: int) -> tuple[LaneNode, ...]:
    """Lane nodes of at most 20 of `poses` [P, 3] each, ids from `first_id`, each the next one's predecessor,
    the last leading to node `successor`; no flags (what stood there is not known), no `prox` edges."""
    pieces = [poses[i : i + LANE_SHAPE[0]] for i in range(0, len(poses), LANE_SHAPE[0])]
    return tuple(
        LaneNode(
            first_id + k,
            token,
            piece,
            np.zeros((len(piece), 4), bool),
            (first_id + k + 1 if k + 1 < len(pieces) else successor,),
            (),
            k,
        )
        for k, piece in enumerate(pieces)
    )


def _lane_poses(lanes: tuple[LaneNode, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(poses [N, 20, 3], mask [N, 20]) of `lanes`, as a graph's lane features hold them."""
    poses = np.zeros((len(lanes), LANE_SHAPE[0], 3))
    mask = np.zeros((len(lanes), LANE_SHAPE[0]), bool)
    for i, node in enumerate(lanes):
        poses[i, : len(node.poses)], mask[i, : len(node.poses)] = node.poses, True
    return poses, mask


def _lost_start(poses: np.ndarray, mask: np.ndarray) -> int | None:
    """The index of the lane node (poses [N, 20, 3], mask [N, 20]) a turn from the focal car's pose (the
    origin, heading 0) reaches best, when the car is on no lane node that fits it (none with a pose within
    3 m heading within 20 degrees of its own: tighter than the labels' pi/4, so that a car turning across
    the straight connector its lost turn overlapped counts); else None."""
    if not len(poses):
        return None
    heading = np.abs(wrap_angle(poses[..., 2])) <= LOST_START_YAW_RAD
    near = np.hypot(poses[..., 0], poses[..., 1]) <= DEFAULT_TRAVERSAL.init_distance_m
    if (near & heading & mask).any():
        return None
    no_graph = np.zeros(len(poses), np.int64)
    found, node = turn_targets(np.zeros((1, 3)), no_graph[:1], np.full(1, -1), poses, mask, no_graph)
    return int(node[0]) if found[0] else None


def is_fill_key(key: str) -> bool:
    """Whether a lane key names a node filled into a gap (not one of the map's)."""
    return key.startswith(FILL_KEY_PREFIX)


def filled_graph(graph: HeteroData, filled: Scene, lanes_before: int) -> HeteroData:
    """`graph` (one graph with `lanes_before` lane nodes) extended with the filled nodes of `filled` (its Scene
    after `filled_scene`): their features, their `succ` edges and the vehicles' `v2l` edges to them, as
    `build_heterograph(filled)` has them, and the start nodes recomputed; every other node and edge, and every
    attribute of them, as in `graph` (an appended edge passes messages, was not walked)."""
    full = build_heterograph(filled)
    out = graph.clone()
    lanes = out[LANE]
    for key in ("x", "mask"):
        lanes[key] = torch.cat([graph[LANE][key], full[LANE][key][lanes_before:]])
    lanes.init = full[LANE].init
    lanes.goal = torch.cat([graph[LANE].goal, full[LANE].goal[lanes_before:]])
    for key, value in list(graph[LANE].items()):  # any other per-node attribute: False / 0 for a filled node
        if key not in ("x", "mask", "init", "goal") and torch.is_tensor(value) and len(value) == lanes_before:
            extra = torch.zeros((lanes.x.shape[0] - lanes_before, *value.shape[1:]), dtype=value.dtype)
            lanes[key] = torch.cat([value, extra])
    for et in (SUCC, V2L):
        index = full[et].edge_index
        new = index[1] >= lanes_before
        if et[0] == LANE:
            new |= index[0] >= lanes_before
        store, count = out[et], graph[et].edge_index.shape[1]
        appended = int(new.sum())
        for key, value in list(graph[et].items()):
            if key == "edge_index":
                store[key] = torch.cat([value, index[:, new]], 1)
            elif torch.is_tensor(value) and value.shape[:1] == (count,):
                fill = key == "message_mask"  # an appended edge passes messages; anything else: False / 0
                extra = torch.full((appended, *value.shape[1:]), fill, dtype=value.dtype)
                store[key] = torch.cat([value, extra])
    return out


def fill_lane_gaps(
    scene: Scene, graph: HeteroData | None, max_gap_m: float, turns: bool = False, lost_start: bool = False
) -> tuple[Scene, HeteroData]:
    """(Scene, graph) with the bridged gaps filled: `graph` None is the Scene's own graph, built here."""
    base = build_heterograph(scene) if graph is None else graph
    filled = filled_scene(scene, base, max_gap_m, turns, lost_start)
    if filled is scene:
        return scene, base
    if graph is None:
        return filled, build_heterograph(filled)
    return filled, filled_graph(graph, filled, len(scene.lanes))
