"""Writing the 13 nuScenes v1.0 tables and the prediction split file for a set of annotated scenes.

All records carry the full schema of devkit 1.2.0 (`docs/schema_nuscenes.md`). No sensor data is simulated:
each sample has one key-frame LIDAR_TOP `sample_data` record (whose file does not exist) with its `ego_pose`,
and `num_lidar_pts` / `num_radar_pts` are 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from xhgp.constants import FUTURE_FRAMES, HISTORY_FRAMES
from xhgp.data.agent_attributes import ATTRIBUTES
from xhgp.synth import town
from xhgp.synth.agent_types import AGENT_TYPES, CATEGORY_DESCRIPTIONS
from xhgp.synth.scenes import Box, SceneWindow
from xhgp.synth.simulate import STEP_S, Track
from xhgp.synth.tokens import make_token

BASE_TIMESTAMP_US = 1_600_000_000_000_000
MAP_PNG = "maps/53992ee3023e5494b90c316c183be829.png"  # onenorth's real file name (devkit bitmap.py)
PAST_SAMPLES, FUTURE_SAMPLES = HISTORY_FRAMES - 1, FUTURE_FRAMES  # 2 s of past, 6 s of future
MOVING_SPEED = 0.3  # m/s
PARKED_AFTER_S = 30.0  # stationary for longer than this (before or after) reads as parked
VISIBILITY = (("1", "v0-40"), ("2", "v40-60"), ("3", "v60-80"), ("4", "v80-100"))


def quaternion_from_yaw(yaw: float) -> list[float]:
    """(w, x, y, z) of a rotation by `yaw` radians about +z."""
    return [round(math.cos(yaw / 2.0), 8), 0.0, 0.0, round(math.sin(yaw / 2.0), 8)]


@dataclass
class Tables:
    """The thirteen tables as lists of records, the prediction split {scene name: [tokens]} and, for
    re-simulation, which SUMO agent each instance is {instance token: SUMO id}."""

    records: dict[str, list[dict]]
    prediction_scenes: dict[str, list[str]]
    instance_agents: dict[str, str]


def _stationary_run_s(track: Track) -> np.ndarray:
    """Per frame, the length in seconds of the stationary run it belongs to (0 when moving)."""
    still = track.speed < MOVING_SPEED
    out = np.zeros(len(still))
    i = 0
    while i < len(still):
        if not still[i]:
            i += 1
            continue
        j = i
        while j < len(still) and still[j]:
            j += 1
        out[i:j] = (j - i) * STEP_S
        i = j
    return out


def _attribute(track: Track, index: int, stationary_s: np.ndarray) -> str:
    vclass = track.agent_type.vclass
    moving = track.speed[index] >= MOVING_SPEED
    if vclass == "pedestrian":
        return "pedestrian.moving" if moving else "pedestrian.standing"
    if vclass in ("bicycle", "motorcycle"):
        return "cycle.with_rider"
    if moving:
        return "vehicle.moving"
    return "vehicle.parked" if stationary_s[index] > PARKED_AFTER_S else "vehicle.stopped"


def build_tables(
    windows: list[SceneWindow], boxes: list[list[list[Box]]], tracks: dict[str, Track], seed: int
) -> Tables:
    """All tables for `windows` (with their per-sample `boxes`)."""
    r: dict[str, list[dict]] = {
        name: []
        for name in (
            "category",
            "attribute",
            "visibility",
            "instance",
            "sensor",
            "calibrated_sensor",
            "ego_pose",
            "log",
            "scene",
            "sample",
            "sample_data",
            "sample_annotation",
            "map",
        )
    }
    category_token = {t.category: make_token("category", t.category) for t in AGENT_TYPES}
    for t in AGENT_TYPES:
        r["category"].append(
            {
                "token": category_token[t.category],
                "name": t.category,
                "description": CATEGORY_DESCRIPTIONS[t.category],
            }
        )
    attribute_token = {name: make_token("attribute", name) for name, _ in ATTRIBUTES}
    for name, desc in ATTRIBUTES:
        r["attribute"].append({"token": attribute_token[name], "name": name, "description": desc})
    for token, level in VISIBILITY:
        r["visibility"].append(
            {"token": token, "level": level, "description": f"visibility of whole object is {level}"}
        )
    sensor_token = make_token("sensor", "LIDAR_TOP")
    r["sensor"].append({"token": sensor_token, "channel": "LIDAR_TOP", "modality": "lidar"})

    ctx = _Context(
        r,
        {},
        {},
        tracks,
        {aid: _stationary_run_s(tr) for aid, tr in tracks.items()},
        seed,
        category_token,
        attribute_token,
        sensor_token,
    )
    for window, scene_boxes in zip(windows, boxes, strict=True):
        _write_scene(ctx, window, scene_boxes)
    prediction_scenes = ctx.prediction_scenes

    r["map"].append(
        {
            "token": make_token("map", town.MAP_NAME),
            "log_tokens": [log["token"] for log in r["log"]],
            "category": "semantic_prior",
            "filename": MAP_PNG,
        }
    )
    return Tables(r, prediction_scenes, ctx.instance_agents)


@dataclass
class _Context:
    """What every scene's records are written with: the tables so far and the shared tokens."""

    records: dict[str, list[dict]]
    prediction_scenes: dict[str, list[str]]
    instance_agents: dict[str, str]
    tracks: dict[str, Track]
    stationary: dict[str, np.ndarray]
    seed: int
    category_token: dict[str, str]
    attribute_token: dict[str, str]
    sensor_token: str


def _write_scene(ctx: _Context, window: SceneWindow, scene_boxes: list[list[Box]]) -> None:
    """One scene's log, calibration, instances, annotations, samples, ego poses and sample data."""
    log_token, calib_token = _write_log_and_calibration(ctx, window)
    seed = ctx.seed
    scene_token = make_token("scene", seed, window.name)
    sample_tokens = [make_token("sample", seed, window.name, k) for k in range(len(window.steps))]
    _write_annotations(ctx, window, _instance_runs(ctx, window, scene_boxes), sample_tokens)
    _write_samples(ctx, window, scene_token, sample_tokens, calib_token)
    ctx.records["scene"].append(
        {
            "token": scene_token,
            "log_token": log_token,
            "nbr_samples": len(window.steps),
            "first_sample_token": sample_tokens[0],
            "last_sample_token": sample_tokens[-1],
            "name": window.name,
            "description": f"synthetic town, ego {window.ego_id}, t={window.start_step * STEP_S:.1f}s",
        }
    )


def _write_log_and_calibration(ctx: _Context, window: SceneWindow) -> tuple[str, str]:
    """The scene's log and its lidar's calibration; returns (log token, calibrated sensor token)."""
    seed = ctx.seed
    log_token = make_token("log", seed, window.name)
    ctx.records["log"].append(
        {
            "token": log_token,
            "logfile": f"synthetic-town-seed{seed}-{window.ego_id}",
            "vehicle": "town-ego",
            "date_captured": "2026-01-01",
            "location": town.MAP_NAME,
        }
    )
    calib_token = make_token("calibrated_sensor", seed, window.name)
    ctx.records["calibrated_sensor"].append(
        {
            "token": calib_token,
            "sensor_token": ctx.sensor_token,
            "translation": [0.943713, 0.0, 1.84023],
            "rotation": [
                0.7077955119163518,
                -0.006492242056004365,
                0.010646214713995808,
                -0.7063073142877817,
            ],
            "camera_intrinsic": [],
        }
    )
    return log_token, calib_token


def _instance_runs(
    ctx: _Context, window: SceneWindow, scene_boxes: list[list[Box]]
) -> dict[str, list[tuple[int, Box]]]:
    """Instances: one per agent per contiguous run of annotated samples in this scene, {instance token:
    [(sample index, box)]} in order of first appearance."""
    runs: dict[str, list[tuple[int, Box]]] = {}
    last_seen: dict[str, int] = {}
    run_count: dict[str, int] = {}
    for k, sample_boxes in enumerate(scene_boxes):
        for box in sample_boxes:
            if last_seen.get(box.agent_id) != k - 1:
                run_count[box.agent_id] = run_count.get(box.agent_id, -1) + 1
            last_seen[box.agent_id] = k
            inst = make_token("instance", ctx.seed, window.name, box.agent_id, run_count[box.agent_id])
            runs.setdefault(inst, []).append((k, box))
    return runs


def _write_annotations(
    ctx: _Context, window: SceneWindow, runs: dict[str, list[tuple[int, Box]]], sample_tokens: list[str]
) -> None:
    """The instances and their sample annotations (grouped by sample), and the scene's prediction tokens
    (vehicles with 2 s of past and 6 s of future annotated)."""
    r, tracks, stationary = ctx.records, ctx.tracks, ctx.stationary
    ann_token = {
        (k, inst): make_token("sample_annotation", inst, k) for inst, items in runs.items() for k, _ in items
    }
    annotations_per_sample: list[list[dict]] = [[] for _ in window.steps]
    inst_rows = []
    tokens_for_prediction = []
    for inst, items in runs.items():
        aid = items[0][1].agent_id
        ctx.instance_agents[inst] = aid.split("#")[0]  # a track split at a teleport is still one SUMO agent
        track = tracks[aid]
        t = track.agent_type
        for n, (k, box) in enumerate(items):
            x, y = track.xy[box.index]
            yaw = float(track.yaw[box.index])
            annotations_per_sample[k].append(
                {
                    "token": ann_token[(k, inst)],
                    "sample_token": sample_tokens[k],
                    "instance_token": inst,
                    "visibility_token": "4",
                    "attribute_tokens": [ctx.attribute_token[_attribute(track, box.index, stationary[aid])]],
                    "translation": [round(float(x), 3), round(float(y), 3), round(t.height / 2.0, 3)],
                    "size": [t.width, t.length, t.height],
                    "rotation": quaternion_from_yaw(yaw),
                    "prev": ann_token[(items[n - 1][0], inst)] if n > 0 else "",
                    "next": ann_token[(items[n + 1][0], inst)] if n + 1 < len(items) else "",
                    "num_lidar_pts": 0,
                    "num_radar_pts": 0,
                }
            )
            if (
                t.category.startswith("vehicle.")
                and n >= PAST_SAMPLES
                and len(items) - 1 - n >= FUTURE_SAMPLES
            ):
                tokens_for_prediction.append((k, f"{inst}_{sample_tokens[k]}"))
        inst_rows.append(
            {
                "token": inst,
                "category_token": ctx.category_token[t.category],
                "nbr_annotations": len(items),
                "first_annotation_token": ann_token[(items[0][0], inst)],
                "last_annotation_token": ann_token[(items[-1][0], inst)],
            }
        )
    r["instance"] += inst_rows
    for per_sample in annotations_per_sample:
        r["sample_annotation"] += per_sample
    ctx.prediction_scenes[window.name] = [
        tok for _, tok in sorted(tokens_for_prediction, key=lambda kt: kt[0])
    ]


def _write_samples(
    ctx: _Context, window: SceneWindow, scene_token: str, sample_tokens: list[str], calib_token: str
) -> None:
    """The scene's samples with the ego's pose and a (file-less) lidar sample_data each."""
    r, seed = ctx.records, ctx.seed
    ego = ctx.tracks[window.ego_id]
    sd_tokens = [make_token("sample_data", seed, window.name, k) for k in range(len(window.steps))]
    n = len(window.steps)
    for k, step in enumerate(window.steps):
        timestamp = BASE_TIMESTAMP_US + step * int(STEP_S * 1_000_000)
        r["sample"].append(
            {
                "token": sample_tokens[k],
                "timestamp": timestamp,
                "prev": sample_tokens[k - 1] if k > 0 else "",
                "next": sample_tokens[k + 1] if k + 1 < n else "",
                "scene_token": scene_token,
            }
        )
        i = ego.index_of(step)
        pose_token = make_token("ego_pose", seed, window.name, k)
        r["ego_pose"].append(
            {
                "token": pose_token,
                "timestamp": timestamp,
                "rotation": quaternion_from_yaw(float(ego.yaw[i])),
                "translation": [round(float(ego.xy[i, 0]), 3), round(float(ego.xy[i, 1]), 3), 0.0],
            }
        )
        r["sample_data"].append(
            {
                "token": sd_tokens[k],
                "sample_token": sample_tokens[k],
                "ego_pose_token": pose_token,
                "calibrated_sensor_token": calib_token,
                "timestamp": timestamp,
                "fileformat": "pcd",
                "is_key_frame": True,
                "height": 0,
                "width": 0,
                "filename": f"samples/LIDAR_TOP/{sd_tokens[k]}.pcd.bin",
                "prev": sd_tokens[k - 1] if k > 0 else "",
                "next": sd_tokens[k + 1] if k + 1 < n else "",
            }
        )
