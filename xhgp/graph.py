"""`build_heterograph(scene)`: the PyG `HeteroData` of a Scene, a pure function of it.

Edges are recomputed from the Scene's geometry with the paper's rules (see `graph_schema`), so an edited
Scene (an inserted, moved or removed agent, dropped lanes) gets exactly the edges it should. Every node and
edge type is always present, possibly empty, so that graphs batch together whatever they contain.

Per graph it also carries the behaviour-cloning labels: `lane.init` (start nodes), `lane.goal` (where the
recorded future ends), `visited` on the succ / prox edges walked, and `y` [1, 12, 2], the focal future.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
from torch_geometric.data import HeteroData

from xhgp.constants import FUTURE_FRAMES
from xhgp.data.agent_attributes import attribute_code
from xhgp.data.scene import AgentState, Scene
from xhgp.graph_schema import (
    AGENT_LANE_RADIUS_M,
    AGENT_SHAPE,
    FOCAL_INDEX,
    INTERACTION_RADIUS_M,
    LANE,
    LANE_SHAPE,
    P2V,
    PEDESTRIAN,
    PROX,
    SUCC,
    V2L,
    V2V,
    VEHICLE,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

    from torch_geometric.data.storage import EdgeStorage


def _lane_arrays(scene: Scene) -> tuple[torch.Tensor, torch.Tensor]:
    """(x [N, poses * features] float32, zero past a node's poses; mask [N, poses]) of the lane nodes."""
    n_lanes = len(scene.lanes)
    lane_x = np.zeros((n_lanes, *LANE_SHAPE), dtype=np.float32)
    lane_mask = np.zeros((n_lanes, LANE_SHAPE[0]), dtype=bool)
    if n_lanes:
        lengths = np.array([len(node.poses) for node in scene.lanes])
        node_of_pose = np.repeat(np.arange(n_lanes), lengths)
        step_of_pose = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        lane_x[node_of_pose, step_of_pose, :3] = np.concatenate([node.poses for node in scene.lanes])
        lane_x[node_of_pose, step_of_pose, 3:] = np.concatenate([node.flags for node in scene.lanes])
        lane_mask[node_of_pose, step_of_pose] = True
    x = torch.from_numpy(lane_x.reshape(n_lanes, LANE_SHAPE[0] * LANE_SHAPE[1]))
    return x, torch.from_numpy(lane_mask)


def _agent_arrays(agents: Sequence[AgentState]) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
    """(x [N, frames * features] float32, zero where unobserved; mask [N, frames]; each agent's most recent
    observed position [N, 2] float64, zeros without one)."""
    n = len(agents)
    if n == 0:
        x = np.zeros((0, AGENT_SHAPE[0] * AGENT_SHAPE[1]), dtype=np.float32)
        return torch.from_numpy(x), torch.zeros((0, AGENT_SHAPE[0]), dtype=torch.bool), np.zeros((0, 2))
    history = np.stack([a.history for a in agents])  # [N, frames, features]
    mask = np.stack([a.history_mask for a in agents]).astype(bool)
    x = (history * mask[..., None]).astype(np.float32)
    last = mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)  # the last observed frame
    pos = np.where(mask.any(1)[:, None], history[np.arange(n), last, :2], 0.0).astype(np.float64)
    return torch.from_numpy(x.reshape(n, AGENT_SHAPE[0] * AGENT_SHAPE[1])), torch.from_numpy(mask), pos


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[len(a), len(b)] Euclidean distances between points a [A, 2] and b [B, 2] (metres)."""
    return np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])


def _edge_array(pairs: np.ndarray) -> torch.Tensor:
    """[2, E] int64 edge index of a [2, E] integer array."""
    return torch.from_numpy(np.ascontiguousarray(pairs, dtype=np.int64))


def _edges(pairs: Sequence[tuple[int, int]]) -> torch.Tensor:
    """[2, E] int64 edge index of (source, destination) pairs."""
    return _edge_array(np.asarray(pairs, dtype=np.int64).reshape(-1, 2).T)


def graph_agents(scene: Scene) -> dict[str, tuple[AgentState, ...]]:
    """The agents behind each agent node type, in graph order (the focal agent is vehicle FOCAL_INDEX, 0)."""
    return {VEHICLE: (scene.focal, *scene.vehicles()), PEDESTRIAN: tuple(scene.pedestrians())}


def node_ids(scene: Scene) -> dict[str, list[str]]:
    """Stable ids of the graph's nodes, in graph order, per node type: lane `token:piece`, agent instance
    tokens (vehicle 0 is the focal agent)."""
    agents = graph_agents(scene)
    return {
        LANE: [n.key for n in scene.lanes],
        **{nt: [a.instance_token for a in agents[nt]] for nt in agents},
    }


def build_heterograph(scene: Scene) -> HeteroData:
    """The Scene's heterograph: node types lane / vehicle (focal = 0) / pedestrian; five edge types."""
    data = HeteroData()
    agents = graph_agents(scene)
    vehicles, pedestrians = agents[VEHICLE], agents[PEDESTRIAN]

    n_lanes = len(scene.lanes)
    data[LANE].x, data[LANE].mask = _lane_arrays(scene)
    ids = {node.node_id: i for i, node in enumerate(scene.lanes)}

    positions = {}
    for node_type, agents in ((VEHICLE, vehicles), (PEDESTRIAN, pedestrians)):
        data[node_type].x, data[node_type].mask, positions[node_type] = _agent_arrays(agents)
        data[node_type].attribute = torch.tensor(
            [attribute_code(a.attribute) for a in agents], dtype=torch.long
        )
    veh_pos, ped_pos = positions[VEHICLE], positions[PEDESTRIAN]

    succ = [(ids[n.node_id], ids[s]) for n in scene.lanes for s in n.successors if s in ids]
    prox = [(ids[n.node_id], ids[p]) for n in scene.lanes for p in n.proximal if p in ids]
    data[SUCC].edge_index = _edges(succ)
    data[PROX].edge_index = _edges(prox)

    # vehicles -> lanes: within 10 m of any pose; the focal agent to every lane
    v2l = [np.stack([np.full(n_lanes, FOCAL_INDEX), np.arange(n_lanes)])]
    if n_lanes and len(vehicles) > 1:
        poses = np.concatenate([n.poses[:, :2] for n in scene.lanes])
        starts = np.cumsum([0] + [len(n.poses) for n in scene.lanes[:-1]])
        near = _distances(veh_pos[1:], poses) <= AGENT_LANE_RADIUS_M  # [V-1, P]
        close = np.logical_or.reduceat(near, starts, axis=1)  # [V-1, lanes]: any pose within the radius
        vehicle, lane = np.nonzero(close)
        v2l.append(np.stack([vehicle + 1, lane]))
    data[V2L].edge_index = _edge_array(np.concatenate(v2l, axis=1))

    d_vv = _distances(veh_pos, veh_pos)
    v2v = np.stack(np.nonzero(d_vv < INTERACTION_RADIUS_M))
    data[V2V].edge_index = _edge_array(v2v[:, v2v[0] != v2v[1]])
    d_pv = _distances(ped_pos, veh_pos) if len(ped_pos) else np.zeros((0, len(veh_pos)))
    data[P2V].edge_index = _edge_array(np.stack(np.nonzero(d_pv < INTERACTION_RADIUS_M)))

    # behaviour-cloning labels
    init = torch.zeros(n_lanes, dtype=torch.bool)
    init[[ids[i] for i in scene.traversal.initial_nodes if i in ids]] = True
    goal = torch.zeros(n_lanes, dtype=torch.bool)
    if scene.traversal.node_sequence and scene.traversal.node_sequence[-1] in ids:
        goal[ids[scene.traversal.node_sequence[-1]]] = True
    data[LANE].init = init
    data[LANE].goal = goal
    walked = {(ids[a], ids[b]) for a, b in scene.traversal.edges if a in ids and b in ids}
    data[SUCC].visited = torch.tensor([e in walked for e in succ], dtype=torch.bool)
    data[PROX].visited = torch.tensor([e in walked for e in prox], dtype=torch.bool)

    future = np.zeros((1, FUTURE_FRAMES, 2), dtype=np.float32)
    future[0, : len(scene.focal.future)] = scene.focal.future
    data.y = torch.from_numpy(future)
    data.token = scene.token
    return data


def keep_edges(store: EdgeStorage, keep: torch.Tensor) -> None:
    """Keep the edges of one relation's edge store where `keep` [E] bool is True, every per-edge attribute
    (`visited`, ...) with them; in place."""
    for key, value in list(store.items()):
        store[key] = value[:, keep] if key == "edge_index" else value[keep]


def with_agent_futures(graph: HeteroData, scene: Scene, futures: dict[str, np.ndarray] | None) -> HeteroData:
    """`graph` with every agent node's future and box: `future` [N, 12, 2] float32 metres, agent frame (NaN
    where unknown, and for the focal node, whose future is `y`), `future_heading` [N, 12] radians (agent
    frame, 0 along +y, from the motion; a stopped agent keeps its heading) and `box` [N, 2] (width, length)
    metres, for vehicles and pedestrians. `futures`: {instance token: [12, 2]}, None when no agent's future is known."""
    futures = futures or {}
    for node_type, agents in graph_agents(scene).items():
        future = np.full((len(agents), FUTURE_FRAMES, 2), np.nan, dtype=np.float32)
        known = np.zeros(len(agents), dtype=bool)
        for i, agent in enumerate(agents):
            if agent is not scene.focal and agent.instance_token in futures:
                future[i] = np.asarray(futures[agent.instance_token], dtype=np.float32)[:FUTURE_FRAMES]
                known[i] = True
        heading = np.zeros((len(agents), FUTURE_FRAMES), dtype=np.float32)
        if known.any():
            positions = np.array([a.position for a in agents], dtype=np.float64).reshape(-1, 2)[known]
            current = np.array([a.current_heading for a in agents], dtype=np.float64)[known]
            heading[known] = _headings(positions, current, future[known])
        graph[node_type].future = torch.from_numpy(future)
        graph[node_type].future_heading = torch.from_numpy(heading)
        graph[node_type].box = torch.tensor([a.size[:2] for a in agents], dtype=torch.float32).reshape(-1, 2)
    return graph


MOVING_M = 0.05  # a step shorter than this keeps the previous heading (a stopped agent keeps its own)


def _headings(positions: np.ndarray, headings: np.ndarray, futures: np.ndarray) -> np.ndarray:
    """[N, 12] float32 headings (radians, agent frame, 0 along +y, positive left) of futures [N, 12, 2] from
    their motion, for agents at `positions` [N, 2] heading `headings` [N]: each step is taken from the last
    known point (the current position before the first); a step shorter than MOVING_M or to an unknown
    point keeps the heading before it."""
    points = np.asarray(futures, dtype=np.float64)
    n, frames = points.shape[:2]
    known = np.isfinite(points).all(axis=2)
    anchors = np.concatenate([np.asarray(positions, dtype=np.float64).reshape(n, 1, 2), points], axis=1)
    last_known = np.maximum.accumulate(np.where(known, np.arange(1, frames + 1), 0), axis=1)
    previous = np.concatenate([np.zeros((n, 1), dtype=int), last_known[:, :-1]], axis=1)
    step = points - np.take_along_axis(anchors, previous[..., None], axis=1)
    with np.errstate(invalid="ignore"):
        moving = known & np.isfinite(step).all(axis=2) & (np.hypot(step[..., 0], step[..., 1]) >= MOVING_M)
    latest = np.maximum.accumulate(np.where(moving, np.arange(frames), -1), axis=1)
    angles = np.arctan2(-step[..., 0], step[..., 1])
    moved = np.take_along_axis(angles, np.maximum(latest, 0), axis=1)
    return np.where(latest >= 0, moved, np.asarray(headings, dtype=np.float64)[:, None]).astype(np.float32)


# What an agent store without futures is given: (attribute, shape after the rows, fill value).
UNKNOWN_FUTURES = (
    ("future", (FUTURE_FRAMES, 2), float("nan")),
    ("future_heading", (FUTURE_FRAMES,), 0.0),
    ("box", (2,), 0.0),
)


def ensure_agent_futures(graph: HeteroData) -> HeteroData:
    """A graph without agent futures (a factual sample) given unknown ones (NaN) and zero boxes, so it
    batches with graphs that have them."""
    for node_type in (VEHICLE, PEDESTRIAN):
        if "future" not in graph[node_type]:
            n = graph[node_type].x.shape[0]
            for attr, shape, value in UNKNOWN_FUTURES:
                graph[node_type][attr] = torch.full((n, *shape), value)
    return graph
