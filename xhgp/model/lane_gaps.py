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

import torch
from torch_geometric.data import HeteroData

from xhgp.constants import SCENE_EXTENT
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


def _poses(graph: HeteroData) -> tuple[torch.Tensor, torch.Tensor]:
    """(poses [N, 20, 3] x, y metres and yaw radians, agent frame; mask [N, 20] True = a real pose)."""
    lanes = graph[LANE]
    return lanes.x.view(-1, *LANE_SHAPE)[..., :3], lanes.mask


def _wrap(angle: torch.Tensor) -> torch.Tensor:
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def gap_bridges(graph: HeteroData, max_gap_m: float, turns: bool = False) -> torch.Tensor:
    """[2, B] long: the `succ` edges (from, to) that bridge a lost lane node, by the first rule above (and,
    with `turns`, the third), each within its own graph of a batch."""
    poses, mask = _poses(graph)
    n = poses.shape[0]
    edges = graph[SUCC].edge_index
    if n == 0:
        return edges.new_zeros((2, 0))
    owner = node_graphs(graph[LANE])
    has_successor = torch.zeros(n, dtype=torch.bool)
    has_successor[edges[0]] = True
    has_predecessor = torch.zeros(n, dtype=torch.bool)
    has_predecessor[edges[1]] = True
    real = mask.any(1)
    ends = torch.nonzero(~has_successor & real).flatten()
    starts = torch.nonzero(~has_predecessor & real).flatten()
    if not len(ends):
        return edges.new_zeros((2, 0))
    last = mask.long().sum(1).sub(1).clamp(min=0)
    end_pose = poses[ends, last[ends]].double()  # [D, 3]
    found = torch.zeros(len(ends), dtype=torch.bool)
    bridges = ends.new_zeros((2, 0))
    if len(starts):
        start_pose = poses[starts, 0].double()  # [S, 3]
        d = start_pose[None, :, :2] - end_pose[:, None, :2]  # [D, S, 2]
        yaw = end_pose[:, 2:3]  # heading 0 along +y, positive to the left: forward is (-sin, cos)
        along = -torch.sin(yaw) * d[..., 0] + torch.cos(yaw) * d[..., 1]
        across = (torch.cos(yaw) * d[..., 0] + torch.sin(yaw) * d[..., 1]).abs()
        turn = _wrap(start_pose[None, :, 2] - end_pose[:, None, 2]).abs()
        fits = (
            (along > 0)
            & (along <= max_gap_m)
            & (across <= BRIDGE_LATERAL_M + BRIDGE_LATERAL_PER_M * along)
            & (turn <= BRIDGE_YAW_RAD)
            & (ends[:, None] != starts[None, :])
            & (owner[ends][:, None] == owner[starts][None, :])
        )
        score = torch.where(fits, across + 0.05 * along, torch.full_like(along, math.inf))
        best = score.argmin(1)
        found = torch.isfinite(score.gather(1, best[:, None]).squeeze(1))
        bridges = torch.stack([ends[found], starts[best[found]]])
    if turns:
        bridges = torch.cat([bridges, _turn_bridges(poses, mask, owner, ends[~found], end_pose[~found])], 1)
    return bridges.to(edges.dtype)


def _turn_bridges(
    poses: torch.Tensor, mask: torch.Tensor, owner: torch.Tensor, ends: torch.Tensor, end_pose: torch.Tensor
) -> torch.Tensor:
    """[2, B] the third rule's bridges: from each dead end `ends` [D] (last poses `end_pose` [D, 3], float64)
    that lies inside the map's crop to the node whose first pose a turn from it reaches best."""
    x0, x1, y0, y1 = SCENE_EXTENT
    x, y = end_pose[:, 0], end_pose[:, 1]
    inside = torch.stack([x - x0, x1 - x, y - y0, y1 - y]).amin(0) >= INTERIOR_MARGIN_M
    ends, end_pose = ends[inside], end_pose[inside]
    found, target = turn_targets(end_pose, owner[ends], ends, poses, mask, owner)
    return torch.stack([ends[found], target[found]])


def turn_targets(
    end_pose: torch.Tensor,
    end_owner: torch.Tensor,
    exclude: torch.Tensor,
    poses: torch.Tensor,
    mask: torch.Tensor,
    owner: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor]:
    """(found [D] bool, node [D] long): for each pose `end_pose` [D, 3] (float64, agent frame) of graph
    `end_owner` [D], the lane node (not `exclude` [D]) whose first pose a turn of at most 100 degrees from it
    reaches best within 30 m: its sideways offset within 1.5 m plus a fifth of the distance of where a circular
    arc of that turn ends. poses [N, 20, 3], mask [N, 20] and owner [N] are the lane nodes'."""
    real = torch.nonzero(mask.any(1)).flatten()
    if not len(end_pose) or not len(real):
        none = torch.zeros(len(end_pose), dtype=torch.long)
        return none.bool(), none
    start_pose = poses[real, 0].double()
    d = start_pose[None, :, :2] - end_pose[:, None, :2]
    yaw = end_pose[:, 2:3]
    along = -torch.sin(yaw) * d[..., 0] + torch.cos(yaw) * d[..., 1]
    left = -(torch.cos(yaw) * d[..., 0] + torch.sin(yaw) * d[..., 1])  # positive to the left
    turn = _wrap(start_pose[None, :, 2] - end_pose[:, None, 2])  # positive: a left turn
    arc_left = along * torch.tan(turn / 2)  # where a circular arc of that turn ends, sideways
    miss = (left - arc_left).abs()
    distance = torch.hypot(d[..., 0], d[..., 1])
    fits = (
        (along > 0)
        & (distance <= TURN_BRIDGE_M)
        & (turn.abs() <= TURN_BRIDGE_YAW_RAD)
        & (miss <= BRIDGE_LATERAL_M + TURN_LATERAL_PER_M * distance)
        & (exclude[:, None] != real[None, :])
        & (end_owner[:, None] == owner[real][None, :])
    )
    score = torch.where(fits, miss + 0.05 * distance, torch.full_like(miss, math.inf))
    best = score.argmin(1)
    return torch.isfinite(score.gather(1, best[:, None]).squeeze(1)), real[best]


def start_heading_its_way(graph: HeteroData, max_gap_m: float) -> torch.Tensor | None:
    """[N] bool: `init` with each graph of a batch whose focal agent is on no lane node starting on the node the
    second rule above gives, or None where no graph is changed (every agent is on a lane node, or no pose
    heading its way is near its line of travel)."""
    poses, mask = _poses(graph)
    n = poses.shape[0]
    if n == 0:
        return None
    owner = node_graphs(graph[LANE])
    graphs = int(owner.max()) + 1
    x, y, yaw = poses[..., 0].double(), poses[..., 1].double(), poses[..., 2].double()
    distance = torch.hypot(x, y)
    heading_ok = (_wrap(yaw).abs() <= START_YAW_RAD) & mask
    on_lane = torch.zeros(graphs, dtype=torch.bool)
    on_lane[owner[((distance <= START_DISTANCE_M) & heading_ok).any(1)]] = True
    near_line = heading_ok & (x.abs() <= START_LATERAL_M) & (distance <= max_gap_m)
    node_nearest = torch.where(near_line, distance, torch.full_like(distance, math.inf)).amin(1)  # [N]
    graph_nearest = torch.full((graphs,), math.inf, dtype=torch.float64)
    graph_nearest = graph_nearest.scatter_reduce(0, owner, node_nearest, "amin")
    moved = ~on_lane & torch.isfinite(graph_nearest)
    if not moved.any():
        return None
    best = torch.isfinite(node_nearest) & (node_nearest == graph_nearest[owner])
    index = torch.arange(n)
    first = torch.full((graphs,), n, dtype=torch.long).scatter_reduce(
        0, owner[best], index[best], "amin"
    )  # ties: the graph's first node, as a single graph's argmin picks it
    start = graph[LANE].init.clone()
    start[moved[owner]] = False
    start[first[moved]] = True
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
