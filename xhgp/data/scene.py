"""`Scene`: one prediction sample in the focal agent's frame, typed, frozen and editable by copy.

Frame (as the devkit's `convert_global_coords_to_local`): origin at the focal agent's current position,
+y along its heading, +x to its right. Yaws stored in a Scene are relative to the focal agent's heading:
0 points along +y, positive turns left (counter-clockwise); a direction of yaw t is (-sin t, cos t).
Time runs at 2 Hz: histories hold the current frame and 4 past frames, oldest first (index 4 = now);
futures hold 12 frames (6 s). Units: metres, seconds, radians, m/s.

A Scene round-trips through JSON exactly (`to_json` / `from_json`), and `to_global` takes any agent-frame
output back to global coordinates.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from xhgp.constants import FUTURE_FRAMES, SCENE_EXTENT
from xhgp.data.agent_attributes import UNKNOWN as UNKNOWN_ATTRIBUTE

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

LANE_POSES = 20
HISTORY_FEATURES = ("x", "y", "speed", "acceleration", "yaw_rate")
LANE_FLAGS = ("stop_line", "turn_stop", "ped_crossing", "traffic_light")


def node_type_of(category: str) -> str:
    """The graph node type of a nuScenes category: humans are pedestrians, everything else (bicycles and
    motorcycles included) a vehicle."""
    return "pedestrian" if category.startswith("human.") else "vehicle"


SCHEMA_VERSION = 2  # 2: lane nodes carry their piece index (stable ids)


def _rotate(xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    x, y = xy[..., 0], xy[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def global_to_agent(xy: ArrayLike, translation: ArrayLike, yaw: float) -> np.ndarray:
    """Global points [..., 2] -> the frame of an agent at `translation` with global `yaw` (the devkit's
    convert_global_coords_to_local: rotation by pi/2 - yaw, so the heading becomes +y)."""
    return _rotate(
        np.asarray(xy, dtype=np.float64) - np.asarray(translation, dtype=np.float64)[:2], math.pi / 2.0 - yaw
    )


def agent_to_global(xy: ArrayLike, translation: ArrayLike, yaw: float) -> np.ndarray:
    """Inverse of `global_to_agent`."""
    return (
        _rotate(np.asarray(xy, dtype=np.float64), yaw - math.pi / 2.0)
        + np.asarray(translation, dtype=np.float64)[:2]
    )


@dataclass(frozen=True, eq=False)
class AgentState:
    """An agent's recent past and shape.

    history: [5, 5] float64, oldest first, columns [x m, y m, speed m/s, acceleration m/s^2, yaw rate rad/s],
        agent frame; 0 where the devkit has no value.
    history_mask: [5] bool, True where the frame was observed.
    heading: [5] float64, yaw relative to the focal heading (0 where unobserved).
    size: (width, length, height) metres.
    attribute: nuScenes' attribute now (`agent_attributes`: vehicle.parked, ...; "" unknown).
    """

    instance_token: str
    category: str  # nuScenes category name, e.g. vehicle.bicycle
    node_type: str  # "vehicle" (bicycles and motorcycles included) or "pedestrian"
    history: np.ndarray
    history_mask: np.ndarray
    heading: np.ndarray
    size: tuple[float, float, float]
    attribute: str = UNKNOWN_ATTRIBUTE

    @cached_property
    def _last_observed(self) -> int | None:
        """Index of the most recent observed frame (None when none was); the arrays are never written in place."""
        valid = np.flatnonzero(self.history_mask)
        return int(valid[-1]) if len(valid) else None

    @property
    def position(self) -> np.ndarray:
        """[2] the most recent observed position (agent frame)."""
        last = self._last_observed
        return self.history[last, :2] if last is not None else np.zeros(2)

    @property
    def current_heading(self) -> float:
        """Heading (rad, agent frame) at the last observed frame, 0 when never observed."""
        last = self._last_observed
        return float(self.heading[last]) if last is not None else 0.0


@dataclass(frozen=True, eq=False)
class FocalAgent(AgentState):
    """The agent whose future is predicted.

    future: [12, 2] float64, its recorded future positions, agent frame.
    translation: (x, y) global position now, metres; rotation: (w, x, y, z) global orientation quaternion.
    """

    future: np.ndarray = field(default_factory=lambda: np.zeros((FUTURE_FRAMES, 2)))
    translation: tuple[float, float] = (0.0, 0.0)
    rotation: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    @property
    def global_yaw(self) -> float:
        """The focal agent's global yaw (rad) from its rotation quaternion."""
        w, x, y, z = self.rotation  # scale-invariant form: stored quaternions are not exactly unit
        return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


@dataclass(frozen=True, eq=False)
class LaneNode:
    """A lane-graph node: up to 20 poses 1 m apart along a lane or lane connector.

    node_id: its index in this Scene (renumbered by lane edits); `key` is its stable id.
    poses: [n, 3] float64, (x, y, yaw) agent frame, n <= 20.
    flags: [n, 4] bool, per pose (stop_line, turn_stop, ped_crossing, traffic_light).
    successors / proximal: node ids of other nodes in the same Scene.
    piece: which piece of its lane record it is (0 = the first 20 m along the lane).
    """

    node_id: int
    source_token: str  # the lane or lane_connector record it came from
    poses: np.ndarray
    flags: np.ndarray
    successors: tuple[int, ...]
    proximal: tuple[int, ...]
    piece: int = 0

    @property
    def key(self) -> str:
        """The stable id `lane_token:piece`, the same in every edited copy of the Scene."""
        return lane_key(self.source_token, self.piece)


def lane_key(source_token: str, piece: int) -> str:
    """The stable id of a lane node: its lane record's token and piece index."""
    return f"{source_token}:{piece}"


@dataclass(frozen=True)
class Traversal:
    """Behaviour-cloning labels from the focal agent's recorded 6 s future.

    initial_nodes: nodes it may start on (within 3 m, heading within pi/4), or the nearest one.
    node_sequence: the lane nodes visited, in order (at most 15); the last is where it stops (goal).
    edges: the (source, destination) node pairs walked between consecutive visited nodes.
    """

    initial_nodes: tuple[int, ...]
    node_sequence: tuple[int, ...]
    edges: tuple[tuple[int, int], ...]


@dataclass(frozen=True, eq=False)
class Scene:
    """One prediction sample: the focal agent, the other agents and the lane graph, in the agent frame."""

    instance_token: str
    sample_token: str
    map_name: str
    focal: FocalAgent
    agents: tuple[AgentState, ...]
    lanes: tuple[LaneNode, ...]
    traversal: Traversal
    provenance: tuple[str, ...] = ()  # what edited this Scene, one line per edit (the DSL appends)
    extent: tuple[float, float, float, float] = SCENE_EXTENT  # the region it was extracted from (agent frame)

    @property
    def token(self) -> str:
        """The prediction-challenge token `instance_sample`."""
        return f"{self.instance_token}_{self.sample_token}"

    def vehicles(self) -> tuple[AgentState, ...]:
        """The other agents that are vehicles (bicycles and motorcycles included)."""
        return tuple(a for a in self.agents if a.node_type == "vehicle")

    def pedestrians(self) -> tuple[AgentState, ...]:
        """The other agents that are pedestrians."""
        return tuple(a for a in self.agents if a.node_type == "pedestrian")

    def to_global(self, xy: np.ndarray) -> np.ndarray:
        """Agent-frame points [..., 2] -> global [..., 2] metres (inverse of the devkit's transform)."""
        return agent_to_global(xy, self.focal.translation, self.focal.global_yaw)

    def to_local(self, xy: np.ndarray) -> np.ndarray:
        """Global points [..., 2] -> agent frame [..., 2] metres (as the devkit's transform)."""
        return global_to_agent(xy, self.focal.translation, self.focal.global_yaw)

    # --- JSON ---------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The Scene as plain JSON types, with its schema version."""
        return {"schema_version": SCHEMA_VERSION, **_encode(self)}

    def to_json(self) -> str:
        """The Scene as compact JSON text, keys sorted (the form its digest is taken of)."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: dict) -> Scene:
        """The Scene of `to_dict`'s output; ValueError on another schema version."""
        version = data.get("schema_version")
        if version != SCHEMA_VERSION:
            raise ValueError(f"Scene schema version {version!r}, expected {SCHEMA_VERSION}")
        return _decode_scene(data)

    @classmethod
    def from_json(cls, text: str) -> Scene:
        """The Scene of `to_json`'s output."""
        return cls.from_dict(json.loads(text))


_ARRAY_DTYPES = {
    "history": np.float64,
    "history_mask": bool,
    "heading": np.float64,
    "future": np.float64,
    "poses": np.float64,
    "flags": bool,
}


_PLAIN = (str, int, float, bool, type(None))
_FIELD_NAMES: dict[type, tuple[str, ...]] = {}  # per dataclass, its field names (`fields` is slow)


def _encode(obj: object) -> object:
    if isinstance(obj, np.ndarray):
        return {"shape": list(obj.shape), "data": obj.ravel().tolist()}
    names = _FIELD_NAMES.get(type(obj))
    if names is None and hasattr(obj, "__dataclass_fields__"):
        names = _FIELD_NAMES.setdefault(type(obj), tuple(f.name for f in fields(obj)))
    if names is not None:
        return {name: _encode(getattr(obj, name)) for name in names}
    if isinstance(obj, (tuple, list)):
        return [v if type(v) in _PLAIN else _encode(v) for v in obj]
    return obj


def _array(value: dict, name: str) -> np.ndarray:
    return np.asarray(value["data"], dtype=_ARRAY_DTYPES[name]).reshape(value["shape"])


def _agent_kwargs(d: dict) -> dict:
    return {
        "instance_token": d["instance_token"],
        "category": d["category"],
        "node_type": d["node_type"],
        "history": _array(d["history"], "history"),
        "history_mask": _array(d["history_mask"], "history_mask"),
        "heading": _array(d["heading"], "heading"),
        "size": tuple(d["size"]),
        "attribute": d.get("attribute", UNKNOWN_ATTRIBUTE),
    }


def _decode_scene(d: dict) -> Scene:
    f = d["focal"]
    focal = FocalAgent(
        **_agent_kwargs(f),
        future=_array(f["future"], "future"),
        translation=tuple(f["translation"]),
        rotation=tuple(f["rotation"]),
    )
    lanes = tuple(
        LaneNode(
            node_id=n["node_id"],
            source_token=n["source_token"],
            poses=_array(n["poses"], "poses"),
            flags=_array(n["flags"], "flags"),
            successors=tuple(n["successors"]),
            proximal=tuple(n["proximal"]),
            piece=int(n["piece"]),
        )
        for n in d["lanes"]
    )
    t = d["traversal"]
    traversal = Traversal(
        tuple(t["initial_nodes"]), tuple(t["node_sequence"]), tuple(tuple(e) for e in t["edges"])
    )
    return Scene(
        instance_token=d["instance_token"],
        sample_token=d["sample_token"],
        map_name=d["map_name"],
        focal=focal,
        agents=tuple(AgentState(**_agent_kwargs(a)) for a in d["agents"]),
        lanes=lanes,
        traversal=traversal,
        provenance=tuple(d.get("provenance", ())),
        extent=tuple(float(v) for v in d["extent"]),
    )
