"""What the runner measures on one prediction: speeds, manoeuvres, routes, lane visits, start policy,
attention into the focal agent, and clearance to other agents. Pure functions of a `Prediction` and its
`Scene`; every threshold is a named constant documented in docs/runner.md.

Conventions: modes are [K, 12, 2] metres in the agent frame (+y ahead, +x right), starting after the
current position (0, 0); step t (1..12) ends at t x 0.5 s.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import shapely

from xhgp.constants import FRAME_S, FUTURE_FRAMES, future_times
from xhgp.data.geometry import agent_box_at
from xhgp.data.scene import AgentState, Scene
from xhgp.inference import Prediction

STOP_SPEED_MPS = 1.0  # a mode whose mean speed over its last second is below this is "stop"
TURN_ANGLE_RAD = math.radians(30.0)  # heading change at 6 s beyond this is a turn (left +, right -)
MANOEUVRES = ("straight", "left", "right", "stop")
SPEED_SIGN_DEADBAND_MPS = 0.1  # a change of speed smaller than this has sign 0 (no change)


def mode_speeds(modes: np.ndarray) -> np.ndarray:
    """[K, 12] m/s: the speed of each mode over each 0.5 s step, from (0, 0) at t = 0."""
    path = np.concatenate([np.zeros((modes.shape[0], 1, 2)), modes], axis=1)
    return np.linalg.norm(np.diff(path, axis=1), axis=-1) / FRAME_S


def speed_change_sign(change: np.ndarray | float) -> np.ndarray:
    """-1, 0 or +1 per element of a speed change (m/s), 0 within SPEED_SIGN_DEADBAND_MPS (scalars too)."""
    return np.where(np.abs(change) < SPEED_SIGN_DEADBAND_MPS, 0, np.sign(change))


def mean_speed(modes: np.ndarray, probabilities: np.ndarray) -> np.ndarray:
    """[12] m/s: the probability-weighted mean speed at each future step."""
    return (probabilities[:, None] * mode_speeds(modes)).sum(0) / max(float(probabilities.sum()), 1e-12)


def manoeuvre(mode: np.ndarray) -> str:
    """straight / left / right / stop of one mode [12, 2] (thresholds above)."""
    return manoeuvres(mode[None])[0]


def manoeuvres(modes: np.ndarray) -> list[str]:
    """`manoeuvre` of each mode of [K, 12, 2], in order."""
    stopped = (mode_speeds(modes)[:, -2:].mean(1) < STOP_SPEED_MPS).tolist()
    last = (modes[:, -1] - modes[:, -2]).tolist()
    out = []
    for stop, (dx, dy) in zip(stopped, last, strict=True):
        heading = math.atan2(-dx, dy)  # 0 = straight ahead, + left
        if stop:
            out.append("stop")
        elif heading > TURN_ANGLE_RAD:
            out.append("left")
        elif heading < -TURN_ANGLE_RAD:
            out.append("right")
        else:
            out.append("straight")
    return out


def manoeuvre_shares(modes: np.ndarray, probabilities: np.ndarray) -> dict[str, float]:
    """Probability of each manoeuvre (the four sum to the total probability, 1)."""
    shares = dict.fromkeys(MANOEUVRES, 0.0)
    for kind, p in zip(manoeuvres(modes), probabilities.tolist(), strict=True):
        shares[kind] += p
    return shares


def nearest_lane(scene: Scene, point: np.ndarray) -> tuple[str, float] | None:
    """(lane record token, metres) of the lane node whose poses come nearest to `point` [2] (agent frame);
    the first such node on a tie; None for a Scene without lane poses."""
    nodes = [n for n in scene.lanes if len(n.poses)]
    if not nodes:
        return None
    poses = np.concatenate([n.poses[:, :2] for n in nodes])
    owner = np.repeat(np.arange(len(nodes)), [len(n.poses) for n in nodes])
    distance = np.linalg.norm(poses - point, axis=1)
    nearest = int(np.argmin(distance))
    return nodes[int(owner[nearest])].source_token, float(distance[nearest])


def route_of(keys: tuple[str, ...]) -> tuple[str, ...]:
    """A traversal's route: its lane-record tokens in order, consecutive pieces of one record merged."""
    route: list[str] = []
    for key in keys:
        token = key.rsplit(":", 1)[0]
        if not route or route[-1] != token:
            route.append(token)
    return tuple(route)


@dataclass(frozen=True)
class Traversals:
    """Distributions of the sampled traversals: over routes (lane-record sequences), end lanes (the record
    of the last node), lane records visited and lane nodes visited (each: the fraction of samples)."""

    routes: dict[tuple[str, ...], float]
    end_lanes: dict[str, float]
    lane_visits: dict[str, float]
    node_visits: dict[str, float]


def traversal_distributions(prediction: Prediction) -> Traversals:
    total = max(prediction.samples, 1)
    routes: Counter = Counter()
    ends: Counter = Counter()
    lanes: Counter = Counter()
    nodes: Counter = Counter()
    for keys, count in prediction.traversals:
        route = route_of(keys)
        routes[route] += count
        ends[route[-1]] += count
        for token in set(route):
            lanes[token] += count
        for key in set(keys):
            nodes[key] += count

    def share(c: Counter) -> dict:
        return {k: v / total for k, v in sorted(c.items(), key=lambda kv: (-kv[1], kv[0]))}

    return Traversals(share(routes), share(ends), share(lanes), share(nodes))


def total_variation(p: dict, q: dict) -> float:
    """0.5 sum |p - q| over the union of keys (a missing key has probability 0)."""
    return 0.5 * sum(abs(p.get(k, 0.0) - q.get(k, 0.0)) for k in sorted(set(p) | set(q)))  # a fixed order


def start_policy(prediction: Prediction) -> dict[str, dict[str, float]]:
    """For each node traversals may start on, the policy's probabilities of its options (destination lane
    keys and "goal")."""
    out = {}
    for start in prediction.start_nodes:
        options = {d: p for (s, d), p in prediction.edge_probabilities.items() if s == start}
        options["goal"] = prediction.goal_probabilities.get(start, 0.0)
        out[start] = dict(sorted(options.items()))
    return out


def focal_attention(prediction: Prediction, focal_id: str) -> list[dict]:
    """Per layer: the focal agent's type-level weights {self, v2v, p2v} and its incoming edges with their
    importance (object-level weight x the type-level weight of the edge's relation), strongest first."""
    layers = []
    for layer in prediction.attention:
        types = layer.types["vehicle"].of(focal_id)
        incoming = []
        for relation, edges in layer.edges.items():
            if relation not in types:
                continue
            for source, weight in edges.into(focal_id).items():
                incoming.append(
                    {
                        "relation": relation,
                        "source": source,
                        "weight": weight,
                        "importance": weight * types[relation],
                    }
                )
        incoming.sort(key=lambda e: (-e["importance"], e["source"]))
        layers.append({"type": types, "incoming": incoming})
    return layers


def agent_future(agent: AgentState) -> tuple[np.ndarray, np.ndarray]:
    """The agent's positions [12, 2] and headings [12] over the next 6 s at its current velocity (the runner's
    assumption for agents without a recorded future; a stopped agent stays where it is)."""
    valid = np.flatnonzero(agent.history_mask)
    velocity = np.zeros(2)
    if len(valid) >= 2:
        a, b = valid[-2], valid[-1]
        velocity = (agent.history[b, :2] - agent.history[a, :2]) / ((b - a) * FRAME_S)
    t = future_times()[:, None]
    positions = agent.position + t * velocity
    speed = float(np.hypot(*velocity))
    heading = math.atan2(-velocity[0], velocity[1]) if speed > 0.3 else agent.current_heading
    return positions, np.full(FUTURE_FRAMES, heading)


def clearance(modes: np.ndarray, agent: AgentState) -> np.ndarray:
    """[K] metres: each mode's smallest distance, over the 12 steps, from its position to the agent's box at
    the same step (0 when the mode's point is inside the box)."""
    positions, headings = agent_future(agent)
    boxes = [
        shapely.Polygon(agent_box_at(p, h, agent.size)) for p, h in zip(positions, headings, strict=True)
    ]
    out = np.empty(len(modes))
    for k, mode in enumerate(modes):
        out[k] = min(box.distance(shapely.Point(*xy)) for box, xy in zip(boxes, mode, strict=True))
    return out


def find_agent(scene: Scene, agent_id: str) -> AgentState | None:
    if agent_id == scene.focal.instance_token:
        return scene.focal
    return next((a for a in scene.agents if a.instance_token == agent_id), None)
