"""Extracting `Scene`s from any nuScenes-format dataroot through the devkit (real nuScenes or the town).

Per token: the focal agent's history and future from `PredictHelper`; the other vehicles and pedestrians in
the region (50 m either side, 20 m behind, 80 m ahead) with their 2 s histories; the lane nodes of the region
from a per-map `MapIndex` (devkit discretisation, spatially indexed); successor edges along and between lanes
(`get_outgoing_lane_ids`), proximal edges between nodes within 4 m whose mean yaws differ by at most pi/4;
and the ground-truth traversal.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields
from typing import TYPE_CHECKING, TypeVar

import numpy as np
import shapely
from nuscenes import NuScenes
from nuscenes.eval.common.utils import quaternion_yaw
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.prediction import PredictHelper
from pyquaternion import Quaternion
from scipy.spatial import cKDTree

from xhgp.constants import FRAME_US, FUTURE_FRAMES, HISTORY_FRAMES, wrap_angle
from xhgp.data.agent_attributes import UNKNOWN as UNKNOWN_ATTRIBUTE
from xhgp.data.extraction_settings import DEFAULT_SETTINGS, ExtractionSettings
from xhgp.data.map_index import MapIndex
from xhgp.data.scene import (
    AgentState,
    FocalAgent,
    LaneNode,
    Scene,
    agent_to_global,
    global_to_agent,
    node_type_of,
)
from xhgp.data.traversal import ground_truth_traversal
from xhgp.errors import UserError

if TYPE_CHECKING:
    ToLocal = Callable[[np.ndarray], np.ndarray]  # global [..., 2] m -> the focal agent's frame


def _yaw(record: dict) -> float:
    return quaternion_yaw(Quaternion(record["rotation"]))


T = TypeVar("T")


class _MemoHelper(PredictHelper):
    """The devkit's PredictHelper remembering what extraction asks of it again and again: each (instance,
    sample)'s kinematics, which every agent's history asks for in each of the five samples it appears in,
    its velocity (the devkit's acceleration asks for the current and the previous one) and each annotation's
    yaw. The values are the devkit's own functions' results."""

    MAX_ENTRIES = 400_000  # about 60 MB; cleared when full (samples come scene by scene)

    def __init__(self, nusc: NuScenes) -> None:
        super().__init__(nusc)
        self._memo: dict[tuple, object] = {}

    def _remembered(self, key: tuple, compute: Callable[[], T]) -> T:
        """What `compute()` gives for `key`, computed once."""
        value = self._memo.get(key)
        if value is None:
            if len(self._memo) >= self.MAX_ENTRIES:
                self._memo.clear()
            value = self._memo[key] = compute()
        return value

    def kinematics(self, instance_token: str, sample_token: str) -> tuple[float, float, float]:
        """(speed m/s, acceleration m/s^2, yaw rate rad/s) of the agent at that sample, by the devkit's
        definitions (differences to its previous annotation); 0 where the devkit gives none."""

        def compute() -> tuple[float, float, float]:
            kin = [
                self.get_velocity_for_agent(instance_token, sample_token),
                self.get_acceleration_for_agent(instance_token, sample_token),
                self.get_heading_change_rate_for_agent(instance_token, sample_token),
            ]
            return tuple(float(v) for v in np.nan_to_num(kin, nan=0.0))

        return self._remembered(("k", instance_token, sample_token), compute)

    def yaw(self, annotation: dict) -> float:
        """The annotation's global yaw (rad), as the devkit computes it."""
        return self._remembered(("y", annotation["token"]), lambda: _yaw(annotation))

    def get_velocity_for_agent(
        self, instance_token: str, sample_token: str, max_time_diff: float = 1.5
    ) -> float:
        return self._remembered(
            ("v", instance_token, sample_token, max_time_diff),
            lambda: super(_MemoHelper, self).get_velocity_for_agent(
                instance_token, sample_token, max_time_diff
            ),
        )


def load_map(dataroot: str, map_name: str) -> NuScenesMap:
    """The devkit's map expansion of `map_name`, or one clear error naming its file."""
    path = f"{dataroot}/maps/expansion/{map_name}.json"
    try:
        return NuScenesMap(dataroot, map_name)
    except FileNotFoundError:
        raise UserError(
            f"the map expansion file {path} is missing: restore it (or rebuild the dataset)"
        ) from None
    except (
        ValueError,
        KeyError,
        IndexError,
        TypeError,
        AssertionError,
    ) as exc:  # JSONDecodeError is a ValueError
        raise UserError(
            f"the map expansion file {path} is unreadable ({type(exc).__name__}: {str(exc)[:120]}): "
            "restore it (or rebuild the dataset)"
        ) from None


class SceneExtractor:
    """Turns prediction tokens into Scenes; holds the devkit objects and one MapIndex per map."""

    def __init__(self, nusc: NuScenes, settings: ExtractionSettings = DEFAULT_SETTINGS) -> None:
        self.nusc = nusc
        self.helper = _MemoHelper(nusc)
        self.settings = settings
        self._maps: dict[str, MapIndex] = {}
        self._tracks: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def map_index(self, map_name: str) -> MapIndex:
        """The `MapIndex` of `map_name` (lane nodes, spatial index, successors), loaded once."""
        if map_name not in self._maps:
            self._maps[map_name] = MapIndex(load_map(self.nusc.dataroot, map_name))
        return self._maps[map_name]

    # --- agents ---------------------------------------------------------------------------------------
    def _frames(
        self, instance: str, sample: str, current: dict, to_local: ToLocal
    ) -> list[tuple[int, dict, np.ndarray]]:
        """(slot, annotation, position [2] in the focal frame) of each observed history frame of one agent
        (slot 4 = now, 0 = 2 s ago)."""
        t_now = self.nusc.get("sample", sample)["timestamp"]
        past = self.helper.get_past_for_agent(instance, sample, 2, in_agent_frame=False, just_xy=False)
        observed = []
        for rec in [current, *past]:
            dt = t_now - self.nusc.get("sample", rec["sample_token"])["timestamp"]
            slot = HISTORY_FRAMES - 1 - round(dt / FRAME_US)
            if 0 <= slot < HISTORY_FRAMES:
                observed.append((slot, rec))
        xy = to_local(np.array([rec["translation"][:2] for _, rec in observed], dtype=np.float64))
        return [(slot, rec, xy[i]) for i, (slot, rec) in enumerate(observed)]

    def _history(
        self, instance: str, frames: list[tuple[int, dict, np.ndarray]], focal_yaw: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """history [5, 5] (x, y m; speed m/s, acceleration m/s^2, yaw rate rad/s: the devkit's, 0 where it
        has none), mask [5], heading [5] rad of one agent, oldest first (slot 4 = now)."""
        history = np.zeros((HISTORY_FRAMES, 5))
        mask = np.zeros(HISTORY_FRAMES, dtype=bool)
        heading = np.zeros(HISTORY_FRAMES)
        for slot, rec, xy in frames:
            history[slot] = [xy[0], xy[1], *self.helper.kinematics(instance, rec["sample_token"])]
            mask[slot] = True
            heading[slot] = float(wrap_angle(self.helper.yaw(rec) - focal_yaw))
        return history, mask, heading

    def _agent_state(
        self, ann: dict, frames: list[tuple[int, dict, np.ndarray]], focal_yaw: float
    ) -> AgentState:
        history, mask, heading = self._history(ann["instance_token"], frames, focal_yaw)
        return AgentState(
            instance_token=ann["instance_token"],
            category=ann["category_name"],
            node_type=node_type_of(ann["category_name"]),
            history=history,
            history_mask=mask,
            heading=heading,
            size=tuple(float(v) for v in ann["size"]),
            attribute=self._attribute(ann),
        )

    def _attribute(self, ann: dict) -> str:
        """The annotation's attribute name now ("" when it has none)."""
        tokens = ann.get("attribute_tokens") or ()
        return self.nusc.get("attribute", tokens[0])["name"] if tokens else UNKNOWN_ATTRIBUTE

    def _inside(self, xy: np.ndarray) -> np.ndarray:
        x_min, x_max, y_min, y_max = self.settings.extent
        return (xy[..., 0] >= x_min) & (xy[..., 0] <= x_max) & (xy[..., 1] >= y_min) & (xy[..., 1] <= y_max)

    # --- the Scene ------------------------------------------------------------------------------------
    def scene(self, token: str) -> Scene:
        """The Scene of one prediction token `instance_sample`."""
        try:
            instance, sample = token.split("_")
            focal_ann = self.helper.get_sample_annotation(instance, sample)
        except (ValueError, KeyError):
            raise UserError(
                f"unknown prediction token {token!r} (expected INSTANCE_SAMPLE of this dataset)"
            ) from None
        map_name = self.helper.get_map_name_from_sample_token(sample)
        focal_yaw = _yaw(focal_ann)
        translation = np.asarray(focal_ann["translation"][:2])
        rotation = tuple(float(v) for v in focal_ann["rotation"])

        def to_local(xy: np.ndarray) -> np.ndarray:
            return global_to_agent(xy, translation, focal_yaw)

        base = self._agent_state(focal_ann, self._frames(instance, sample, focal_ann, to_local), focal_yaw)
        future = self.helper.get_future_for_agent(instance, sample, 6, in_agent_frame=True)
        focal = FocalAgent(
            **{f.name: getattr(base, f.name) for f in fields(AgentState)},
            future=np.asarray(future, dtype=np.float64).reshape(-1, 2),
            translation=(float(translation[0]), float(translation[1])),
            rotation=rotation,
        )
        agents = []
        for ann in sorted(self.helper.get_annotations_for_sample(sample), key=lambda a: a["instance_token"]):
            if ann["instance_token"] == instance or not ann["category_name"].startswith(
                self.settings.categories
            ):
                continue
            frames = self._frames(ann["instance_token"], sample, ann, to_local)
            if self._inside(np.array([xy for _, _, xy in frames]).reshape(-1, 2)).any():
                agents.append(self._agent_state(ann, frames, focal_yaw))

        lanes = self._lanes(map_name, to_local, focal_yaw, translation)
        traversal = ground_truth_traversal(lanes, future, self.settings.extent, self.settings.traversal)
        return Scene(
            instance, sample, map_name, focal, tuple(agents), lanes, traversal, (), self.settings.extent
        )

    def recorded_agent_futures(self, scene: Scene) -> dict[str, np.ndarray]:
        """{instance token: [12, 2] float64} the recorded future of every other agent of a factual Scene, in
        its agent frame (metres), NaN at the steps it was not annotated (placed by timestamp, as the
        history is). The training loss's interaction term reads them (`graph.with_agent_futures`). The
        annotations after the prediction instant, as `PredictHelper.get_future_for_agent` walks them, read
        from each instance's track (`_track`)."""
        t_now = self._sample_time(scene.sample_token)
        futures = np.full((len(scene.agents), FUTURE_FRAMES, 2), np.nan)
        for i, agent in enumerate(scene.agents):
            times, xy = self._track(agent.instance_token)
            after = int(np.searchsorted(times, t_now, side="right"))
            for time_us, point in zip(times[after:], xy[after:], strict=True):
                slot = round((int(time_us) - t_now) / FRAME_US) - 1
                if slot >= FUTURE_FRAMES:
                    break
                if slot >= 0:
                    futures[i, slot] = point
        local = scene.to_local(futures)
        return {agent.instance_token: local[i] for i, agent in enumerate(scene.agents)}

    def _sample_time(self, sample_token: str) -> int:
        return int(self.nusc.get("sample", sample_token)["timestamp"])

    def _track(self, instance_token: str) -> tuple[np.ndarray, np.ndarray]:
        """An instance's annotations in order: timestamps [M] microseconds, global xy [M, 2] metres
        (remembered per instance: a split's samples share their agents)."""
        if instance_token not in self._tracks:
            times, xy = [], []
            token = self.nusc.get("instance", instance_token)["first_annotation_token"]
            while token:
                rec = self.nusc.get("sample_annotation", token)
                times.append(self._sample_time(rec["sample_token"]))
                xy.append(rec["translation"][:2])
                token = rec["next"]
            self._tracks[instance_token] = (
                np.asarray(times, dtype=np.int64),
                np.asarray(xy, dtype=np.float64).reshape(-1, 2),
            )
        return self._tracks[instance_token]

    def _lanes(
        self, map_name: str, to_local: ToLocal, focal_yaw: float, translation: np.ndarray
    ) -> tuple[LaneNode, ...]:
        index = self.map_index(map_name)
        x_min, x_max, y_min, y_max = self.settings.extent
        corners = np.array([[x_min, y_min], [x_max, y_min], [x_max, y_max], [x_min, y_max]])
        region = shapely.Polygon(agent_to_global(corners, translation, focal_yaw))
        candidates = [int(m) for m in index.query(region)]
        kept: list[int] = []
        local_poses: dict[int, np.ndarray] = {}
        if candidates:  # every candidate's poses in one transform (element-wise: the same numbers)
            global_poses = np.concatenate([index.nodes[m].poses for m in candidates])
            lengths = np.array([len(index.nodes[m].poses) for m in candidates])
            starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
            xy_all = to_local(global_poses[:, :2])
            inside = np.logical_or.reduceat(self._inside(xy_all), starts)
            for j in np.flatnonzero(inside).tolist():
                m, pose_rows = candidates[j], slice(starts[j], starts[j] + lengths[j])
                kept.append(m)
                local_poses[m] = np.concatenate(
                    [xy_all[pose_rows], wrap_angle(global_poses[pose_rows, 2:3] - focal_yaw)], axis=1
                )
        scene_id = {m: i for i, m in enumerate(kept)}
        successors = [tuple(scene_id[n] for n in index.successors(m) if n in scene_id) for m in kept]
        proximal = self._proximal([local_poses[m] for m in kept], successors)
        return tuple(
            LaneNode(
                i,
                index.nodes[m].lane_token,
                local_poses[m],
                index.nodes[m].flags.copy(),
                successors[i],
                proximal[i],
                index.nodes[m].piece,
            )
            for i, m in enumerate(kept)
        )

    def _proximal(self, poses: list[np.ndarray], successors: list[tuple[int, ...]]) -> list[tuple[int, ...]]:
        """Symmetric pairs within `proximal_distance_m` with mean yaws within `proximal_yaw_rad`, not successors."""
        if not poses:
            return []
        xy = np.concatenate([p[:, :2] for p in poses])
        owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(poses)])
        yaw = np.concatenate([p[:, 2] for p in poses])
        counts = np.array([len(p) for p in poses])
        starts = np.cumsum(counts) - counts
        # per node np.mean's numbers: reduceat sums each node's poses with the same pairwise summation
        sines = (np.add.reduceat(np.sin(yaw), starts) / counts).tolist()
        cosines = (np.add.reduceat(np.cos(yaw), starts) / counts).tolist()
        mean_yaw = np.array([math.atan2(y, x) for y, x in zip(sines, cosines, strict=True)])
        pairs = cKDTree(xy).query_pairs(self.settings.proximal_distance_m, output_type="ndarray")
        first, second = owner[pairs[:, 0]], owner[pairs[:, 1]]
        apart = first != second
        low, high = np.minimum(first[apart], second[apart]), np.maximum(first[apart], second[apart])
        n = len(poses)
        codes = np.unique(low * n + high)  # node pairs a < b, each once
        linked = np.array(
            sorted({min(i, j) * n + max(i, j) for i, succ in enumerate(successors) for j in succ}),
            dtype=np.int64,
        )
        codes = codes[~np.isin(codes, linked)]
        a, b = codes // n, codes % n
        aligned = np.abs(wrap_angle(mean_yaw[a] - mean_yaw[b])) <= self.settings.proximal_yaw_rad
        a, b = a[aligned], b[aligned]
        src, dst = np.concatenate([a, b]), np.concatenate([b, a])
        order = np.lexsort((dst, src))  # by node, then neighbour
        bounds = np.searchsorted(src[order], np.arange(n + 1))
        neighbours = dst[order].tolist()
        return [tuple(neighbours[bounds[i] : bounds[i + 1]]) for i in range(n)]
