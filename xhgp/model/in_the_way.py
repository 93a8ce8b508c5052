"""Who is in the way of each sampled path: the first agent ahead of the focal car along the path's arc length.

Computed from the graph the model sees (the agents' observed histories, the lane nodes' poses), so a DSL edit
or a perception mask acts through it, and an agent the perception lost is in nobody's way. An agent is in the
way of a path when, on one of the path's lane nodes and ahead of the focal agent's projection,

- a vehicle (bicycles and motorcycles included): its centre lies within `VEHICLE_BAND_M` of the node's
  centreline - a 1.8 m wide car whose box reaches within about half a lane of the path;
- a pedestrian: the nearest pose of the node is on a pedestrian crossing, and the pedestrian is within
  `PEDESTRIAN_BAND_M` of it now or will be in `PEDESTRIAN_LOOKAHEAD_S` at its current velocity (on, or
  walking onto, a crossing the path crosses).

The first agent is not always the one a driver brakes for: a bicycle 8 m ahead at 5 m/s, held at its speed,
would ride through a car stopped 25 m ahead. The binding agent of a path is the one in the way that leaves
the focal car the least room at the horizon - the smallest arc length plus speed x `BINDING_HORIZON_S` - so
a follower can brake for both (the first and the binding agent are the same where nobody further binds
more; a multi-anticipative driver as in Treiber, Kesting, Helbing 2006, "Delays, inaccuracies and
anticipation in microscopic traffic models").

Work is done per (lane node, agent of the node's graph) and gathered per path, so a path's leader depends on
its own graph only.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch

from xhgp.constants import FRAME_S, FUTURE_FRAMES
from xhgp.data.scene import HISTORY_FEATURES
from xhgp.graph_schema import AGENT_SHAPE, LANE_SHAPE
from xhgp.model.path_geometry import CONTROL_FLAGS, CROSSING_FLAG, PathPolylines, lateral_normal

VEHICLE_BAND_M = 2.0
PEDESTRIAN_BAND_M = 2.5
PEDESTRIAN_LOOKAHEAD_S = 2.0
PEDESTRIAN_MIN_WALK_MPS = 0.2  # slower across the path than this, a pedestrian stands: it never clears
ALONG_TOLERANCE_M = 1.0  # past a node's first or last pose, an agent still counts as on the node
CAR_LENGTH_M = 4.5  # centre-to-centre distance of two cars bumper to bumper (no box sizes in the graph)
PEDESTRIAN_CLEARANCE_M = 2.75  # half a car and half a pedestrian
MIN_MOVING_M = 0.05  # a displacement between frames below this gives no direction of motion
BINDING_HORIZON_S = FUTURE_FRAMES * FRAME_S  # the prediction horizon, 6 s
QUEUE_STANDING_MPS = 0.5  # slower along the path than this, a vehicle beyond the first agent ends a queue
QUEUE_JAM_GAP_M = 2.5  # the gap a car keeps to the one in front in a standing queue (the town's min gap)
SPEED = HISTORY_FEATURES.index("speed")  # a column of an agent history frame


@dataclass(frozen=True)
class SceneGeometry:
    """What the rollout needs of a batch's raw inputs. lane_poses [N, 20, 2] m, lane_mask [N, 20],
    lane_crossing [N, 20] bool, lane_graph [N]; agents (vehicles then pedestrians of the batch) agent_position
    [A, 2] m at each agent's last observed frame, agent_velocity [A, 2] m/s (0 where unknown), agent_speed
    [A] m/s, agent_graph [A], agent_is_pedestrian [A], agent_present [A] (observed at least once and not
    the focal agent); focal_speed [B] m/s; lane_control [N, 20] bool, a pose on a stop line or at a traffic
    light (`path_geometry.CONTROL_FLAGS`); agent_attribute [A] long, each agent's nuScenes attribute code
    (`agent_attributes`; None: not read)."""

    lane_poses: torch.Tensor
    lane_mask: torch.Tensor
    lane_crossing: torch.Tensor
    lane_graph: torch.Tensor
    agent_position: torch.Tensor
    agent_velocity: torch.Tensor
    agent_speed: torch.Tensor
    agent_graph: torch.Tensor
    agent_is_pedestrian: torch.Tensor
    agent_present: torch.Tensor
    focal_speed: torch.Tensor
    num_graphs: int
    lane_control: torch.Tensor | None = None
    agent_attribute: torch.Tensor | None = None


@dataclass(frozen=True)
class PathLeaders:
    """The first agent in the way of each path [U]: gap (m, bumper to bumper along the path, inf when none),
    speed (m/s along the path, >= 0), agent (index into the batch's vehicles then pedestrians, -1 when
    none), is_pedestrian; binding: when asked for, the same of the agent that binds each path most;
    acceleration: the leader's predicted acceleration over the horizon (m/s^2; None: it keeps its speed);
    clear_s: when the leader will have left the path's way (s; inf for a vehicle or a standing pedestrian,
    and where there is no leader): a pedestrian walking across at its current velocity; acceleration_std:
    how uncertain the predicted acceleration is (m/s^2; None: not predicted); queue: when asked for, the same
    of the nearest vehicle standing beyond the first agent (the end of the queue the first agent is in);
    room_offset [U] m: how much less room than its gap this leader leaves (the queue's end: the first agent's
    length and a jam gap in front of it; None: none); walker_agent [U], walker_gap [U] m and walker_clear_s
    [U] s: when asked for, the nearest pedestrian walking across the path beyond this leader (-1: none), the
    room the leader has before it (inf: none) and when it will have left the way (`walker_beyond`)."""

    gap: torch.Tensor
    speed: torch.Tensor
    agent: torch.Tensor
    is_pedestrian: torch.Tensor
    binding: PathLeaders | None = None
    acceleration: torch.Tensor | None = None
    clear_s: torch.Tensor | None = None
    acceleration_std: torch.Tensor | None = None
    queue: PathLeaders | None = None
    room_offset: torch.Tensor | None = None
    walker_agent: torch.Tensor | None = None
    walker_gap: torch.Tensor | None = None
    walker_clear_s: torch.Tensor | None = None

    def each(self) -> tuple[PathLeaders, ...]:
        """The leaders a follower brakes for, in order: the first agent, then the binding one and the queue's
        end when present."""
        return (self, *(c for c in (self.binding, self.queue) if c is not None))

    def stacked(self, field: str) -> torch.Tensor:
        """[U, L] one of the fields of the L leaders of `each`, side by side."""
        return torch.stack([getattr(c, field) for c in self.each()], 1)


def last_observed_frame(mask: torch.Tensor) -> torch.Tensor:
    """[A] the index of each row's last True frame of mask [A, frames] (-1: never observed)."""
    order = torch.arange(mask.shape[1], device=mask.device)
    return torch.where(mask, order, -1).max(1).values


def scene_geometry(
    lane_x: torch.Tensor,
    lane_mask: torch.Tensor,
    lane_graph: torch.Tensor,
    agents: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]],
    focal: torch.Tensor,
    attributes: torch.Tensor | None = None,
) -> SceneGeometry:
    """From the graph's node features: lane_x [N, 20 * 7], lane_mask [N, 20], lane_graph [N]; `agents`:
    (x [A_t, 5 * 5], mask [A_t, 5], graph [A_t]) for vehicles, then pedestrians; focal [B] vehicle index of
    each graph's focal agent; attributes [A] the agents' attribute codes (None: not read)."""
    lanes = lane_x.view(-1, *LANE_SHAPE)
    positions, velocities, speeds, graphs, is_ped, present = [], [], [], [], [], []
    focal_speed = None
    for kind, (x, mask, graph) in enumerate(agents):
        h = x.view(-1, *AGENT_SHAPE)
        order = torch.arange(mask.shape[1], device=mask.device)
        last = last_observed_frame(mask)
        prev = last_observed_frame(mask & (order < last.unsqueeze(1)))
        rows = torch.arange(h.shape[0], device=h.device)
        at_last = h[rows, last.clamp(min=0)]
        at_prev = h[rows, prev.clamp(min=0)]
        step = at_last[:, :2] - at_prev[:, :2]
        moving = (prev >= 0) & (step.norm(dim=-1) > MIN_MOVING_M)
        direction = step / step.norm(dim=-1, keepdim=True).clamp(min=1e-6)
        speed = at_last[:, SPEED].clamp(min=0)
        velocity = torch.where(moving.unsqueeze(1), direction * speed.unsqueeze(1), torch.zeros_like(step))
        here = last >= 0
        if kind == 0:
            here = here.clone()
            here[focal] = False
            focal_speed = at_last[focal, SPEED].clamp(min=0)
        positions.append(at_last[:, :2])
        velocities.append(velocity)
        speeds.append(speed)
        graphs.append(graph)
        is_ped.append(torch.full_like(graph, kind, dtype=torch.bool))
        present.append(here)
    return SceneGeometry(
        lanes[..., :2],
        lane_mask,
        lanes[..., CROSSING_FLAG] > 0.5,
        lane_graph,
        torch.cat(positions),
        torch.cat(velocities),
        torch.cat(speeds),
        torch.cat(graphs),
        torch.cat(is_ped),
        torch.cat(present),
        focal_speed,
        int(focal.shape[0]),
        (lanes[..., CONTROL_FLAGS] > 0.5).any(-1),
        attributes,
    )


@dataclass(frozen=True)
class WhoLeads:
    """Which leaders `first_in_the_way` finds besides each path's first agent. binding: the binding agent
    (`BINDING_HORIZON_S`); queue (with binding): the nearest vehicle standing beyond the first agent
    (`queue_end`); walkers: the nearest pedestrian walking across beyond each leader (`walker_beyond`);
    walkers_past_the_end: a pedestrian walking across the straight run past a path's last pose is in its way
    as one on a crossing node is (a short path, of a car standing in a queue, often ends before the crosswalk
    beyond its leader); vehicle_beyond_walker (with queue): where a pedestrian is first, the queue's end is the
    nearest vehicle beyond it whatever its speed (the walker crosses and walks off; that car is then in front)."""

    binding: bool = False
    queue: bool = False
    walkers: bool = False
    walkers_past_the_end: bool = False
    vehicle_beyond_walker: bool = False


def first_in_the_way(
    geometry: SceneGeometry,
    sequences: torch.Tensor,
    path_graph: torch.Tensor,
    polylines: PathPolylines,
    who: WhoLeads = WhoLeads(),
) -> PathLeaders:
    """The leader of each path, and the others `who` asks for (`PathLeaders.binding`, `queue`, `walker_*`).
    sequences [U, T] lane node per step (-1 = none); path_graph [U]; polylines: the paths' `PathPolylines`
    (each step's arc length, the focal agent's, and the straight run past the path's last pose, where a
    vehicle is in the way as on a node)."""
    g = geometry
    start = polylines.start
    arc_in_node, speed_on_node, clear_on_node, slots = _agents_on_nodes(g)  # [N, K] (inf: not in the way)
    u = sequences.shape[0]
    node = sequences.clamp(min=0)
    arc = polylines.step_arc.unsqueeze(-1) + arc_in_node[node]  # [U, T, K]
    arc = arc.masked_fill((sequences < 0).unsqueeze(-1), float("inf"))
    beyond, speed_beyond, clear_beyond = _agents_beyond_the_end(  # [U, K]
        g, slots[path_graph], polylines, who.walkers_past_the_end
    )
    arc = torch.cat([arc, beyond.unsqueeze(1)], 1)  # [U, T + 1, K]: the run past the end as a last step
    arc = arc.masked_fill(arc <= start.view(-1, 1, 1), float("inf"))  # behind or beside the focal centre
    speed = torch.cat([speed_on_node[node], speed_beyond.unsqueeze(1)], 1)  # [U, T + 1, K]
    clear = torch.cat([clear_on_node[node], clear_beyond.unsqueeze(1)], 1)
    agents = slots[path_graph].unsqueeze(1).expand_as(arc)  # [U, T + 1, K]
    arc, speed, agents = arc.reshape(u, -1), speed.reshape(u, -1), agents.reshape(u, -1)
    clear = clear.reshape(u, -1)
    nearest = arc.argmin(1)
    first = _leader_at(g, arc, speed, agents, start, nearest, clear)
    bound = end = None
    if who.binding:
        reach = arc + speed * BINDING_HORIZON_S  # inf stays inf: an agent not in the way binds nothing
        bound = _leader_at(g, arc, speed, agents, start, reach.argmin(1), clear)
    if who.binding and who.queue:
        first_arc = arc[torch.arange(u, device=arc.device), nearest]
        end = queue_end(g, arc, speed, agents, start, clear, first, first_arc, who.vehicle_beyond_walker)
    if who.walkers:
        first, bound, end = (
            None if c is None else walker_beyond(g, arc, agents, start, clear, c) for c in (first, bound, end)
        )
    return replace(first, binding=bound, queue=end)


def queue_end(
    g: SceneGeometry,
    arc: torch.Tensor,
    speed: torch.Tensor,
    agents: torch.Tensor,
    start: torch.Tensor,
    clear: torch.Tensor,
    first: PathLeaders,
    first_arc: torch.Tensor,
    vehicle_beyond_walker: bool = False,
) -> PathLeaders:
    """The nearest vehicle standing (slower than QUEUE_STANDING_MPS) beyond each path's first agent in the way
    (`_leader_at`'s candidates, `first` and its arc along the path [U]): however the first agent is predicted
    to move, it cannot pass this one's back, so neither can the follower. Its `room_offset` is the first
    agent's length and a jam gap when the first agent is a vehicle (nothing when a pedestrian is first: it
    walks off the path). With `vehicle_beyond_walker`, where a pedestrian is first, the nearest vehicle
    beyond it at any speed."""
    is_vehicle = ~g.agent_is_pedestrian[agents.clamp(min=0)]
    slow = speed < QUEUE_STANDING_MPS
    if vehicle_beyond_walker:
        slow = slow | first.is_pedestrian.unsqueeze(1)
    standing = is_vehicle & slow & (agents != first.agent.unsqueeze(1))
    beyond = torch.where(standing & (arc > first_arc.unsqueeze(1)), arc, torch.full_like(arc, float("inf")))
    end = _leader_at(g, beyond, speed, agents, start, beyond.argmin(1), clear)
    offset = torch.where(first.is_pedestrian, 0.0, CAR_LENGTH_M + QUEUE_JAM_GAP_M).to(end.gap.dtype)
    return replace(end, room_offset=torch.where(torch.isfinite(end.gap), offset, torch.zeros_like(offset)))


def walker_beyond(
    g: SceneGeometry,
    arc: torch.Tensor,
    agents: torch.Tensor,
    start: torch.Tensor,
    clear: torch.Tensor,
    leader: PathLeaders,
) -> PathLeaders:
    """`leader` with the nearest pedestrian walking across its path beyond it (`_leader_at`'s candidates: arc,
    agents, clear [U, C]; start [U] the focal agent's arc): `walker_agent` (-1 where none), `walker_gap`, the
    room the leader has before it
    (centre to centre along the path less PEDESTRIAN_CLEARANCE_M, m; inf where none or no leader), and
    `walker_clear_s`, when it will have left the way (s). A car ahead that must wait for a walker holds the
    queue behind it; a pedestrian standing, or one already out of the way, holds nobody."""
    clearance = torch.where(leader.is_pedestrian, PEDESTRIAN_CLEARANCE_M, CAR_LENGTH_M).to(arc.dtype)
    leader_arc = leader.gap + start + clearance  # inf where there is no leader
    is_ped = g.agent_is_pedestrian[agents.clamp(min=0)]
    walking = is_ped & torch.isfinite(clear) & (clear > 0) & (agents != leader.agent.unsqueeze(1))
    beyond = torch.where(walking & (arc > leader_arc.unsqueeze(1)), arc, torch.full_like(arc, float("inf")))
    rows = torch.arange(arc.shape[0], device=arc.device)
    nearest = beyond.argmin(1)
    best = beyond[rows, nearest]
    found = torch.isfinite(best)
    inf = torch.full_like(best, float("inf"))
    gap = torch.where(found, best - leader_arc - PEDESTRIAN_CLEARANCE_M, inf)
    return replace(
        leader,
        walker_agent=torch.where(found, agents[rows, nearest], -1),
        walker_gap=gap,
        walker_clear_s=torch.where(found, clear[rows, nearest], inf),
    )


def _leader_at(
    g: SceneGeometry,
    arc: torch.Tensor,
    speed: torch.Tensor,
    agents: torch.Tensor,
    start: torch.Tensor,
    where: torch.Tensor,
    clear: torch.Tensor,
) -> PathLeaders:
    """The leaders at candidate `where` [U] of each path's candidates: arc [U, C] (m along the path, inf:
    not in the way), speed [U, C] m/s along it, agents [U, C] agent indices, clear [U, C] s until each has
    left the way; start [U] the focal agent's arc."""
    rows = torch.arange(arc.shape[0], device=arc.device)
    best = arc[rows, where]
    found = torch.isfinite(best)
    agent = torch.where(found, agents[rows, where], -1)
    is_ped = g.agent_is_pedestrian[agent.clamp(min=0)] & found
    clearance = torch.where(is_ped, PEDESTRIAN_CLEARANCE_M, CAR_LENGTH_M).to(best.dtype)
    gap = torch.where(found, best - start - clearance, torch.full_like(best, float("inf")))
    along = torch.where(found, speed[rows, where], torch.zeros_like(best))
    clear_s = torch.where(found, clear[rows, where], torch.full_like(best, float("inf")))
    return PathLeaders(gap, along, agent, is_ped, clear_s=clear_s)


def _agents_on_nodes(g: SceneGeometry) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For each lane node and each agent slot of its graph: (the agent's arc length from the node's first
    pose where it is in the way of a path through the node, else inf, [N, K]; its speed along the node, m/s
    >= 0, [N, K]; the seconds until it has left the way, [N, K] (`_clearing_time`); the slot table [B, K] of
    agent indices, -1 = padding). Speed and seconds are only meaningful where the arc is finite (0 and inf
    elsewhere). Only the (node, agent) pairs `_may_be_in_the_way` keeps are measured against the node's
    poses: most agents of a graph are far from most of its nodes."""
    slots = _slot_table(g.agent_graph, g.agent_present, g.num_graphs)  # [B, K]
    agent = slots[g.lane_graph]  # [N, K]
    a = agent.clamp(min=0)
    candidate = (agent >= 0) & _may_be_in_the_way(g, a) & g.lane_mask.any(1, keepdim=True)
    node, slot = candidate.nonzero(as_tuple=True)  # [M] pairs
    who = a[node, slot]
    pos = g.agent_position[who]  # [M, 2]
    poses = g.lane_poses[node]  # [M, P, 2]
    mask = g.lane_mask[node]
    dist = (pos.unsqueeze(1) - poses).norm(dim=-1).masked_fill(~mask, float("inf"))
    j = dist.argmin(1)  # [M] nearest pose
    rows = torch.arange(node.numel(), device=j.device)
    tan = _pose_tangents(g.lane_poses, g.lane_mask)[node, j]  # [M, 2]
    rel = pos - poses[rows, j]
    along = (rel * tan).sum(-1)
    lateral = (rel * lateral_normal(tan)).sum(-1)
    pose_arc = _pose_arcs(g.lane_poses, g.lane_mask)[node, j]
    inside = along.abs() <= ALONG_TOLERANCE_M
    is_ped = g.agent_is_pedestrian[who]
    vehicle_hit = ~is_ped & (lateral.abs() < VEHICLE_BAND_M)
    velocity = g.agent_velocity[who]
    later = rel + PEDESTRIAN_LOOKAHEAD_S * velocity
    lateral_later = (later * lateral_normal(tan)).sum(-1)
    crossing = g.lane_crossing[node, j]
    ped_hit = (
        is_ped & crossing & ((lateral.abs() < PEDESTRIAN_BAND_M) | (lateral_later.abs() < PEDESTRIAN_BAND_M))
    )
    hit = inside & (vehicle_hit | ped_hit)
    moving = velocity.norm(dim=-1) > 0
    along_speed = torch.where(moving, (velocity * tan).sum(-1), g.agent_speed[who]).clamp(min=0)
    along_speed = torch.where(is_ped, torch.zeros_like(along_speed), along_speed)
    clear = _clearing_time(lateral, (velocity * lateral_normal(tan)).sum(-1), is_ped)
    inf = float("inf")
    arc = torch.full(agent.shape, inf, dtype=along.dtype, device=along.device)
    arc[node, slot] = torch.where(hit, pose_arc + along, torch.full_like(along, inf))
    speed = torch.zeros_like(arc)
    speed[node, slot] = along_speed
    seconds = torch.full_like(arc, inf)
    seconds[node, slot] = clear
    return arc, speed, seconds, slots


def _may_be_in_the_way(g: SceneGeometry, agent: torch.Tensor) -> torch.Tensor:
    """[N, K] False where agent [N, K] (batch indices) cannot be in the way of a path through the node: its
    distance to the node's centre exceeds the node's radius plus the farthest an agent in the way can be from
    its nearest pose (along at most ALONG_TOLERANCE_M; across, a vehicle less than VEHICLE_BAND_M, a
    pedestrian less than PEDESTRIAN_BAND_M now or in PEDESTRIAN_LOOKAHEAD_S at its velocity), with a
    millimetre to spare for rounding."""
    count = g.lane_mask.sum(1, keepdim=True).clamp(min=1)
    weights = g.lane_mask.unsqueeze(-1).to(g.lane_poses.dtype)
    centre = (g.lane_poses * weights).sum(1) / count  # [N, 2]
    spread = (g.lane_poses - centre.unsqueeze(1)).norm(dim=-1).masked_fill(~g.lane_mask, 0.0)
    radius = spread.amax(1)  # [N]
    speed = g.agent_velocity[agent].norm(dim=-1)
    across = torch.where(
        g.agent_is_pedestrian[agent],
        PEDESTRIAN_BAND_M + PEDESTRIAN_LOOKAHEAD_S * speed,
        torch.full_like(speed, VEHICLE_BAND_M),
    )
    reach = torch.sqrt(ALONG_TOLERANCE_M**2 + across**2) + 1e-3
    distance = (g.agent_position[agent] - centre.unsqueeze(1)).norm(dim=-1)
    return distance <= radius.unsqueeze(1) + reach


def _clearing_time(lateral: torch.Tensor, lateral_speed: torch.Tensor, is_ped: torch.Tensor) -> torch.Tensor:
    """Seconds until a pedestrian at `lateral` m from a crossing path, walking across it at `lateral_speed`
    m/s, is beyond PEDESTRIAN_BAND_M on the side it walks to (0 when it already is; inf when it stands, and
    for vehicles)."""
    crossing = lateral_speed.abs() > PEDESTRIAN_MIN_WALK_MPS
    towards = torch.where(lateral_speed > 0, PEDESTRIAN_BAND_M - lateral, PEDESTRIAN_BAND_M + lateral)
    t = (towards / lateral_speed.abs().clamp(min=PEDESTRIAN_MIN_WALK_MPS)).clamp(min=0.0)
    return torch.where(is_ped & crossing, t, torch.full_like(t, float("inf")))


def _agents_beyond_the_end(
    g: SceneGeometry, slots: torch.Tensor, polylines: PathPolylines, walkers: bool = False
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """For each path and each agent slot of its graph ([U, K], slots: [U, K] agent indices, -1 = padding): the
    arc length of a vehicle on the straight run past the path's last pose (inf where none), its speed along
    it (m/s >= 0) and the seconds until it has left the way (inf). Pedestrians are in the way on crossings,
    which the run has none of; with `walkers`, also one walking across the run within PEDESTRIAN_BAND_M of
    it, until it has crossed (`_clearing_time`)."""
    u = slots.shape[0]
    rows = torch.arange(u, device=slots.device)
    end, tangent = polylines.at(rows, polylines.length.unsqueeze(1))  # [U, 1, 2]
    a = slots.clamp(min=0)
    rel = g.agent_position[a] - end  # [U, K, 2]
    along = (rel * tangent).sum(-1)
    lateral = (rel * lateral_normal(tangent)).sum(-1)
    is_ped = g.agent_is_pedestrian[a]
    hit = (slots >= 0) & ~is_ped & (along > 0) & (lateral.abs() < VEHICLE_BAND_M)
    velocity = g.agent_velocity[a]
    inf = torch.full_like(along, float("inf"))
    clear = inf
    if walkers:  # as on a crossing node: within the band now or in PEDESTRIAN_LOOKAHEAD_S, and walking
        normal = lateral_normal(tangent)
        lateral_later = ((rel + PEDESTRIAN_LOOKAHEAD_S * velocity) * normal).sum(-1)
        near = (lateral.abs() < PEDESTRIAN_BAND_M) | (lateral_later.abs() < PEDESTRIAN_BAND_M)
        crossing = _clearing_time(lateral, (velocity * normal).sum(-1), is_ped)
        walking = (slots >= 0) & (along > 0) & near & torch.isfinite(crossing) & (crossing > 0)
        hit = hit | walking
        clear = torch.where(walking, crossing, inf)
    arc = torch.where(hit, polylines.length.unsqueeze(1) + along, inf)
    moving = velocity.norm(dim=-1) > 0
    speed = torch.where(moving, (velocity * tangent).sum(-1), g.agent_speed[a]).clamp(min=0)
    speed = torch.where(is_ped, torch.zeros_like(speed), speed)  # a walker crosses, it does not lead along
    return arc, speed, clear


def _slot_table(agent_graph: torch.Tensor, keep: torch.Tensor, num_graphs: int) -> torch.Tensor:
    """[B, K] the indices of each graph's kept agents, in index order, padded with -1 (K: the most any
    graph has, at least 1)."""
    index = torch.nonzero(keep).flatten()
    graph = agent_graph[index]
    counts = torch.bincount(graph, minlength=num_graphs)
    k = max(int(counts.max()) if counts.numel() else 0, 1)
    order = torch.argsort(graph, stable=True)
    index, graph = index[order], graph[order]
    rank = torch.arange(index.numel(), device=index.device) - (counts.cumsum(0) - counts)[graph]
    table = torch.full((num_graphs, k), -1, dtype=torch.long, device=agent_graph.device)
    table[graph, rank] = index
    return table


def _pose_tangents(poses: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """[N, P, 2] unit tangents of each node's poses from their neighbours (forward difference, backward at
    the last pose; +y for a node with one pose)."""
    forward = torch.cat([poses[:, 1:] - poses[:, :-1], torch.zeros_like(poses[:, :1])], 1)
    has_next = torch.cat([mask[:, 1:], torch.zeros_like(mask[:, :1])], 1) & mask
    backward = torch.cat([torch.zeros_like(poses[:, :1]), poses[:, 1:] - poses[:, :-1]], 1)
    step = torch.where(has_next.unsqueeze(-1), forward, backward)
    length = step.norm(dim=-1, keepdim=True)
    up = poses.new_tensor([0.0, 1.0]).expand_as(step)
    return torch.where(length > 1e-6, step / length.clamp(min=1e-6), up)


def _pose_arcs(poses: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """[N, P] arc length (m) of each pose from its node's first pose."""
    seg = (poses[:, 1:] - poses[:, :-1]).norm(dim=-1) * mask[:, 1:]
    return torch.cat([seg.new_zeros(seg.shape[0], 1), seg.cumsum(1)], 1)
