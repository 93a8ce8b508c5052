"""The heterograph's schema, defined once: node and edge type names, feature layouts, edge rules.

Node features are 2-D (`[N, frames * features]`, histories flattened) so that PyG's explainers can run on
the graph; reshape with `LANE_SHAPE` / `AGENT_SHAPE` inside the model.
"""

from __future__ import annotations

from xhgp.constants import HISTORY_FRAMES
from xhgp.data.scene import HISTORY_FEATURES, LANE_FLAGS, LANE_POSES

LANE, VEHICLE, PEDESTRIAN = "lane", "vehicle", "pedestrian"
NODE_TYPES = (LANE, VEHICLE, PEDESTRIAN)

SUCC = (LANE, "succ", LANE)  # along a lane and from a lane's end to its outgoing lanes
PROX = (LANE, "prox", LANE)  # neighbouring nodes within 4 m, mean yaws within pi/4 (symmetric)
V2L = (VEHICLE, "v2l", LANE)  # each vehicle to the lanes within 10 m; the focal vehicle to every lane
V2V = (VEHICLE, "v2v", VEHICLE)  # vehicles closer than 20 m (both directions, no self loops)
P2V = (PEDESTRIAN, "p2v", VEHICLE)  # pedestrians closer than 20 m to a vehicle
EDGE_TYPES = (SUCC, PROX, V2L, V2V, P2V)
RELATIONS = tuple(et[1] for et in EDGE_TYPES)


def edge_key(edge_type: tuple[str, str, str]) -> str:
    """The string key of an edge type (`lane__succ__lane`), for module dicts and packed files."""
    return "__".join(edge_type)


AGENT_LANE_RADIUS_M = 10.0
INTERACTION_RADIUS_M = 20.0

LANE_FEATURES = ("x", "y", "yaw", *LANE_FLAGS)  # per pose; x, y metres and yaw radians, agent frame
AGENT_FEATURES = HISTORY_FEATURES  # per frame: x, y (m), speed (m/s), acceleration (m/s^2), yaw rate (rad/s)
LANE_SHAPE = (LANE_POSES, len(LANE_FEATURES))  # lane.x is [N, 20 * 7]; lane.mask [N, 20] True = real pose
AGENT_SHAPE = (HISTORY_FRAMES, len(AGENT_FEATURES))  # vehicle.x / pedestrian.x [N, 5 * 5]; .mask [N, 5]
FOCAL_INDEX = 0  # the focal agent is vehicle node 0 of its graph
