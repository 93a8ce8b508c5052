"""Lane-graph gaps left by lost lane nodes, bridged before the model reads a graph (`bridge_lane_gaps_m`).

A lane node the perception lost (Table 3's lane recall, `drop_lanes`) cuts every path through it: the node
before it has no successor, so a traversal must end there, and the trajectory decoder reads a short path as a
car that stops. Two rules repair what a complete map rarely needs (`benchmarks/investigations/lane_gaps.py`
measures what each gives back):

- a node with no successor is joined, by a `succ` edge, to the node that starts nearest straight ahead of its
  last pose - within `max_gap_m`, laterally within 1.5 m plus a tenth of the distance, heading within pi/4 -
  among the nodes with no predecessor (the far side of a lost node has lost its predecessor too);
- a focal agent on no lane node (none with a pose within 3 m heading within pi/4 of its own: its own node was
  lost) starts on the node with the nearest pose heading its way within 2 m of its line of travel (behind or
  ahead, within `max_gap_m`), instead of the nearest node of any heading (an oncoming lane's);
- with `turns` (`bridge_lost_turns`), a node with no successor left unbridged whose last pose lies at least
  5 m inside the map's crop (a crop-edge lane ends at the edge; one inside it lost the connector after it) is
  joined to the node whose first pose a turn of at most 100 degrees from it reaches best, within 30 m,
  whether or not that node has another predecessor (a junction's exit lane keeps the other approaches'
  connectors when one is lost).

Each graph, alone or in a batch, is repaired on its own, so a prediction still depends only on its own graph;
a repaired graph is its own repair. On a complete map the rules rarely apply; one case they do: a lane that
leaves the map's crop and comes back into it is joined across the part cropped away.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
from torch_geometric.data import HeteroData

from xhgp.constants import SCENE_EXTENT, wrap_angle
from xhgp.graph_batch import node_graphs
from xhgp.graph_schema import LANE, LANE_SHAPE, SUCC

BRIDGE_LATERAL_M = 1.5  # how far beside the straight line ahead a bridged node may start, plus...
BRIDGE_LATERAL_PER_M = 0.1  # ... this much per metre ahead (a lost node on a bend)
BRIDGE_YAW_RAD = math.pi / 4
START_DISTANCE_M = 3.0  # the traversal labels' own start rule (`traversal.TraversalSettings.init_*`)
START_YAW_RAD = math.pi / 4
START_LATERAL_M = 2.0  # a start node's pose lies within this of the agent's line of travel
# the third rule: a dead end inside the crop (its only connector lost) turns onto a node that may have
# other predecessors
INTERIOR_MARGIN_M = 5.0  # a dead end this far inside the map's crop lost what came after it
TURN_BRIDGE_M = 30.0
TURN_BRIDGE_YAW_RAD = math.radians(100.0)
TURN_LATERAL_PER_M = 0.2


def graph_lane_poses(graph: HeteroData) -> tuple[np.ndarray, np.ndarray]:
    """(poses [N, 20, 3] float64 x, y metres and yaw radians, agent frame; mask [N, 20] True = a real pose).
    numpy throughout: these graphs are small and on the CPU, where a torch op's fixed cost outweighs its work."""
    lanes = graph[LANE]
    poses = lanes.x.detach().view(-1, *LANE_SHAPE)[..., :3].cpu().numpy().astype(np.float64)
    return poses, lanes.mask.cpu().numpy()


def _frame(end_pose: np.ndarray, start_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(along [D, S], left [D, S], turn [D, S]): each start pose [S, 3] in each end pose's [D, 3] frame -
    metres ahead, metres to the left, and its heading relative (positive: a left turn)."""
    d = start_pose[None, :, :2] - end_pose[:, None, :2]  # [D, S, 2]
    sin, cos = np.sin(end_pose[:, 2:3]), np.cos(end_pose[:, 2:3])  # heading 0 along +y: forward (-sin, cos)
    along = -sin * d[..., 0] + cos * d[..., 1]
    left = -(cos * d[..., 0] + sin * d[..., 1])
    return along, left, wrap_angle(start_pose[None, :, 2] - end_pose[:, None, 2])


def _best(fits: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(found [D] bool, column [D]) of the lowest `score` [D, S] where `fits`, per row (ties: the first)."""
    if not score.shape[1]:
        return np.zeros(len(score), bool), np.zeros(len(score), np.int64)
    best = np.where(fits, score, np.inf).argmin(1)
    return fits[np.arange(len(score)), best], best


def gap_bridges(graph: HeteroData, max_gap_m: float, turns: bool = False) -> torch.Tensor:
    """[2, B] long: the `succ` edges (from, to) that bridge a lost lane node, by the first rule above (and,
    with `turns`, the third), each within its own graph of a batch."""
    edges = graph[SUCC].edge_index
    poses, mask = graph_lane_poses(graph)
    n = poses.shape[0]
    if n == 0:
        return edges.new_zeros((2, 0))
    owner = node_graphs(graph[LANE]).numpy()
    index = edges.numpy()
    has_successor = np.zeros(n, dtype=bool)
    has_successor[index[0]] = True
    has_predecessor = np.zeros(n, dtype=bool)
    has_predecessor[index[1]] = True
    real = mask.any(1)
    ends = np.flatnonzero(~has_successor & real)
    starts = np.flatnonzero(~has_predecessor & real)
    if not len(ends):
        return edges.new_zeros((2, 0))
    last = np.maximum(mask.sum(1) - 1, 0)
    end_pose = poses[ends, last[ends]]  # [D, 3]
    along, left, turn = _frame(end_pose, poses[starts, 0])
    across = np.abs(left)
    fits = (
        (along > 0)
        & (along <= max_gap_m)
        & (across <= BRIDGE_LATERAL_M + BRIDGE_LATERAL_PER_M * along)
        & (np.abs(turn) <= BRIDGE_YAW_RAD)
        & (ends[:, None] != starts[None, :])
        & (owner[ends][:, None] == owner[starts][None, :])
    )
    found, best = _best(fits, across + 0.05 * along)
    pairs = [np.stack([ends[found], starts[best[found]]])]
    if turns:
        pairs.append(_turn_bridges(poses, mask, owner, ends[~found], end_pose[~found]))
    return torch.from_numpy(np.concatenate(pairs, 1)).to(edges.dtype)


def _turn_bridges(
    poses: np.ndarray, mask: np.ndarray, owner: np.ndarray, ends: np.ndarray, end_pose: np.ndarray
) -> np.ndarray:
    """[2, B] the third rule's bridges: from each dead end `ends` [D] (last poses `end_pose` [D, 3]) that
    lies inside the map's crop to the node whose first pose a turn from it reaches best."""
    x0, x1, y0, y1 = SCENE_EXTENT
    x, y = end_pose[:, 0], end_pose[:, 1]
    inside = np.stack([x - x0, x1 - x, y - y0, y1 - y]).min(0) >= INTERIOR_MARGIN_M
    ends, end_pose = ends[inside], end_pose[inside]
    found, target = turn_targets(end_pose, owner[ends], ends, poses, mask, owner)
    return np.stack([ends[found], target[found]])


def turn_targets(
    end_pose: np.ndarray,
    end_owner: np.ndarray,
    exclude: np.ndarray,
    poses: np.ndarray,
    mask: np.ndarray,
    owner: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(found [D] bool, node [D] int): for each pose `end_pose` [D, 3] (float64, agent frame) of graph
    `end_owner` [D], the lane node (not `exclude` [D]) whose first pose a turn of at most 100 degrees from it
    reaches best within 30 m: its sideways offset within 1.5 m plus a fifth of the distance of where a circular
    arc of that turn ends. poses [N, 20, 3], mask [N, 20] and owner [N] are the lane nodes'."""
    real = np.flatnonzero(mask.any(1))
    if not len(end_pose) or not len(real):
        return np.zeros(len(end_pose), bool), np.zeros(len(end_pose), np.int64)
    start_pose = poses[real, 0]
    along, left, turn = _frame(end_pose, start_pose)
    miss = np.abs(left - along * np.tan(turn / 2))  # from where a circular arc of that turn ends, sideways
    distance = np.hypot(along, left)
    fits = (
        (along > 0)
        & (distance <= TURN_BRIDGE_M)
        & (np.abs(turn) <= TURN_BRIDGE_YAW_RAD)
        & (miss <= BRIDGE_LATERAL_M + TURN_LATERAL_PER_M * distance)
        & (exclude[:, None] != real[None, :])
        & (end_owner[:, None] == owner[real][None, :])
    )
    found, best = _best(fits, miss + 0.05 * distance)
    return found, real[best]


def start_heading_its_way(graph: HeteroData, max_gap_m: float) -> torch.Tensor | None:
    """[N] bool: `init` with each graph of a batch whose focal agent is on no lane node starting on the node the
    second rule above gives, or None where no graph is changed (every agent is on a lane node, or no pose
    heading its way is near its line of travel)."""
    poses, mask = graph_lane_poses(graph)
    n = poses.shape[0]
    if n == 0:
        return None
    owner = node_graphs(graph[LANE]).numpy()
    graphs = int(owner.max()) + 1
    x, y, yaw = poses[..., 0], poses[..., 1], poses[..., 2]
    distance = np.hypot(x, y)
    heading_ok = (np.abs(wrap_angle(yaw)) <= START_YAW_RAD) & mask
    on_lane = np.zeros(graphs, dtype=bool)
    on_lane[owner[((distance <= START_DISTANCE_M) & heading_ok).any(1)]] = True
    near_line = heading_ok & (np.abs(x) <= START_LATERAL_M) & (distance <= max_gap_m)
    node_nearest = np.where(near_line, distance, np.inf).min(1)  # [N]
    graph_nearest = np.full(graphs, np.inf)
    np.minimum.at(graph_nearest, owner, node_nearest)
    moved = ~on_lane & np.isfinite(graph_nearest)
    if not moved.any():
        return None
    best = np.isfinite(node_nearest) & (node_nearest == graph_nearest[owner])
    first = np.full(graphs, n, dtype=np.int64)
    np.minimum.at(first, owner[best], np.flatnonzero(best))  # ties: the graph's first node, as argmin picks
    start = graph[LANE].init.clone()
    start[torch.from_numpy(moved[owner])] = False
    start[torch.from_numpy(first[moved])] = True
    return start


def bridge_lane_gaps(graph: HeteroData, max_gap_m: float, turns: bool = False) -> HeteroData:
    """`graph` (one graph or a batch) with its lost lane nodes bridged (module docstring): a copy with the
    bridging `succ` edges appended (every per-edge attribute extended: `visited` False) and `init` moved where
    the focal agent is on no lane node; `graph` itself unchanged, and returned as it is when nothing applies."""
    bridges = gap_bridges(graph, max_gap_m, turns)
    start = start_heading_its_way(graph, max_gap_m)
    if not bridges.shape[1] and start is None:
        return graph
    out = copy.copy(graph)
    store = out[SUCC]
    count = graph[SUCC].edge_index.shape[1]
    for key, value in list(graph[SUCC].items()):
        if key == "edge_index":
            store[key] = torch.cat([value, bridges], 1)
        elif torch.is_tensor(value) and value.shape[:1] == (count,):
            store[key] = torch.cat([value, value.new_zeros((bridges.shape[1], *value.shape[1:]))])
    if start is not None:
        out[LANE].init = start
    return out
