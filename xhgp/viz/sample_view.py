"""A picture of one nuScenes sample: the map around the ego, every annotated agent as an oriented box.

Colours follow the paper's figures: the ego (AV) red, vehicles light blue, bicycles and motorcycles green,
pedestrians blue; a focal agent, when given, dark blue with its 2 s history dashed black and its 6 s
recorded future dashed.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon as MplPolygon
from nuscenes import NuScenes
from nuscenes.eval.common.utils import quaternion_yaw
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.prediction import PredictHelper
from pyquaternion import Quaternion

if TYPE_CHECKING:
    from matplotlib.axes import Axes

COLOURS = {
    "ego": "#d62728",
    "focal": "#08306b",
    "vehicle": "#6baed6",
    "cycle": "#2ca02c",
    "pedestrian": "#1f3fbf",
}


def agent_colour(category: str) -> str:
    if category.startswith("human"):
        return COLOURS["pedestrian"]
    if category in ("vehicle.bicycle", "vehicle.motorcycle"):
        return COLOURS["cycle"]
    return COLOURS["vehicle"]


def box_corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """[4, 2] corners of an oriented box, global metres."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2, width / 2]
    return local @ np.array([[c, s], [-s, c]]) + [x, y]


def draw_box(
    ax: Axes,
    x: float,
    y: float,
    yaw: float,
    length: float,
    width: float,
    colour: str,
    z: int = 6,
    alpha: float = 0.9,
) -> None:
    ax.add_patch(
        MplPolygon(
            box_corners(x, y, yaw, length, width),
            closed=True,
            fc=colour,
            ec="k",
            lw=0.4,
            zorder=z,
            alpha=alpha,
        )
    )


def render_sample(
    nusc: NuScenes,
    nusc_map: NuScenesMap,
    sample_token: str,
    out_path: Path,
    focal_instance: str | None = None,
    radius_m: float = 60.0,
    title: str | None = None,
) -> Path:
    """Draw the sample around the ego (or the focal agent) and save a PNG; returns the path."""
    helper = PredictHelper(nusc)
    sample = nusc.get("sample", sample_token)
    anns = [nusc.get("sample_annotation", t) for t in sample["anns"]]
    ego = None
    if "LIDAR_TOP" in sample["data"]:
        sd = nusc.get("sample_data", sample["data"]["LIDAR_TOP"])
        ego = nusc.get("ego_pose", sd["ego_pose_token"])
    focal = next((a for a in anns if a["instance_token"] == focal_instance), None)
    centre = (
        focal["translation"][:2] if focal else (ego["translation"][:2] if ego else anns[0]["translation"][:2])
    )
    box = (centre[0] - radius_m, centre[1] - radius_m, centre[0] + radius_m, centre[1] + radius_m)

    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    from xhgp.viz.map_layers import draw_map_patch

    draw_map_patch(ax, nusc_map, box)
    if ego is not None:
        draw_box(
            ax,
            *ego["translation"][:2],
            quaternion_yaw(Quaternion(ego["rotation"])),
            4.6,
            1.9,
            COLOURS["ego"],
            z=7,
        )
    for ann in anns:
        x, y = ann["translation"][:2]
        if not (box[0] <= x <= box[2] and box[1] <= y <= box[3]):
            continue
        is_focal = ann is focal
        colour = COLOURS["focal"] if is_focal else agent_colour(ann["category_name"])
        w, length = ann["size"][0], ann["size"][1]
        draw_box(
            ax, x, y, quaternion_yaw(Quaternion(ann["rotation"])), length, w, colour, z=8 if is_focal else 6
        )
    if focal is not None:
        past = helper.get_past_for_agent(focal_instance, sample_token, 2, in_agent_frame=False)
        future = helper.get_future_for_agent(focal_instance, sample_token, 6, in_agent_frame=False)
        here = np.asarray(focal["translation"][:2])[None]
        if len(past):
            p = np.concatenate([here, past])
            ax.plot(p[:, 0], p[:, 1], "k--", lw=1.4, zorder=9, label="history (2 s)")
        if len(future):
            f = np.concatenate([here, future])
            ax.plot(f[:, 0], f[:, 1], "--", color="#444444", lw=1.4, zorder=9, label="recorded future (6 s)")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_title(title or f"sample {sample_token[:8]}", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path)
    plt.close(fig)
    return out_path
