"""Running SUMO at 0.5 s steps and reading its FCD output into per-agent tracks.

SUMO's FCD gives a vehicle's *front bumper* and a navigational angle (0 = north, clockwise); tracks store
the box centre and the mathematical yaw (counter-clockwise from +x), as nuScenes annotations do. A vehicle's
body is placed along the path its bumper traced (`body_along_path`); pedestrians' rare stripe switches of
SUMO's striping model are smoothed (`smooth_jumps`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xhgp.constants import FRAME_S, wrap_angle
from xhgp.synth.agent_types import BY_SUMO_ID, AgentType
from xhgp.synth.sumo_tools import run_sumo_tool

STEP_S = FRAME_S  # SUMO steps on the dataset's 2 Hz grid
TELEPORT_AFTER_S = 300  # SUMO's last resort against gridlock; the gap splits the track (see read_tracks)
JUNCTION_BLOCKER_S = 20  # a vehicle stuck inside a junction this long stops blocking cross traffic
LANE_CHANGE_S = 3.0  # SUMO's lane changes are instantaneous jumps unless given a duration
PEDESTRIAN_MAX_SPEED = 2.2  # m/s; faster steps are stripe switches of SUMO's striping model, smoothed away


@dataclass(frozen=True)
class Track:
    """One SUMO agent over its life in the simulation.

    steps: [n] int, simulation step index (time = step * 0.5 s), strictly increasing, no gaps.
    xy: [n, 2] float64, box centre in the map frame, metres.
    yaw: [n] float64, radians, counter-clockwise from +x.
    speed: [n] float64, m/s as SUMO reports it.
    """

    agent_id: str
    agent_type: AgentType
    steps: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray

    def index_of(self, step: int) -> int | None:
        i = step - int(self.steps[0])
        return i if 0 <= i < len(self.steps) else None


def sumo_options(net: str, routes: str, vtypes: str, seed: int) -> list[str]:
    """SUMO's options for the town (file paths as given): the recording and every re-simulation use exactly
    these, so a replay with the same seed reproduces the recorded run."""
    return [
        "--net-file",
        net,
        "--route-files",
        routes,
        "--additional-files",
        vtypes,
        "--step-length",
        str(STEP_S),
        "--seed",
        str(seed),
        "--no-step-log",
        "--no-warnings",
        "--time-to-teleport",
        str(TELEPORT_AFTER_S),
        "--ignore-route-errors",
        "--ignore-junction-blocker",
        str(JUNCTION_BLOCKER_S),
        "--lanechange.duration",
        str(LANE_CHANGE_S),
        "--pedestrian.model",
        "striping",
        "--collision.action",
        "none",
    ]


def run_simulation(net: Path, routes: Path, vtypes: Path, fcd: Path, end_s: float, seed: int) -> None:
    """Simulate `end_s` seconds at 0.5 s steps, writing floating-car data to `fcd`."""
    options = sumo_options(net.name, routes.name, vtypes.name, seed)
    run_sumo_tool("sumo", [*options, "--end", str(end_s), "--fcd-output", fcd.name], cwd=net.parent)


def read_tracks(fcd: Path) -> dict[str, Track]:
    """Parse an FCD file into tracks keyed by SUMO id. A track with a gap is split into `id#k` pieces."""
    rows: dict[str, list[tuple[int, float, float, float, float]]] = {}
    types: dict[str, str] = {}
    for _, elem in ET.iterparse(str(fcd), events=("end",)):
        if elem.tag != "timestep":
            continue
        step = round(float(elem.get("time")) / STEP_S)
        for agent in elem:
            aid = agent.get("id")
            types.setdefault(aid, agent.get("type"))
            x, y = float(agent.get("x")), float(agent.get("y"))
            yaw = math.radians(90.0 - float(agent.get("angle")))  # navigational degrees -> yaw
            rows.setdefault(aid, []).append((step, x, y, yaw, float(agent.get("speed"))))
        elem.clear()

    tracks: dict[str, Track] = {}
    for aid, data in rows.items():
        agent_type = BY_SUMO_ID[types[aid]]
        arr = np.asarray(data, dtype=np.float64)
        steps = arr[:, 0].astype(np.int64)
        if agent_type.vclass == "pedestrian":
            xy = smooth_jumps(arr[:, 1:3], PEDESTRIAN_MAX_SPEED * STEP_S)
            yaw = wrap_angle(arr[:, 3])
        else:
            xy, yaw = body_along_path(arr[:, 1:3], float(arr[0, 3]), agent_type.length)
        breaks = np.flatnonzero(np.diff(steps) != 1) + 1
        for k, idx in enumerate(np.split(np.arange(len(steps)), breaks)):
            key = aid if k == 0 else f"{aid}#{k}"
            tracks[key] = Track(key, agent_type, steps[idx], xy[idx], yaw[idx], arr[idx, 4])
    return tracks


def smooth_jumps(xy: np.ndarray, max_step: float, max_half_window: int = 8) -> np.ndarray:
    """Spread each step longer than `max_step` metres over a window around it (linear interpolation).

    xy: [n, 2] positions at consecutive steps. The window grows until every step inside it is short enough.
    Steps that stay too long even with the widest window are left as they are (none seen in practice).
    """
    out = xy.copy()
    for i in np.flatnonzero(np.linalg.norm(np.diff(xy, axis=0), axis=1) > max_step):
        for w in range(1, max_half_window + 1):
            lo, hi = max(int(i) - w, 0), min(int(i) + 1 + w, len(out) - 1)
            t = np.linspace(0.0, 1.0, hi - lo + 1)[:, None]
            seg = out[lo] + t * (out[hi] - out[lo])
            if np.all(np.linalg.norm(np.diff(seg, axis=0), axis=1) <= max_step):
                out[lo : hi + 1] = seg
                break
    return out


def body_along_path(front: np.ndarray, start_yaw: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Box centre [n, 2] and yaw [n] of a vehicle whose body follows the path its front bumper traced.

    SUMO moves the front bumper along lane polylines and reports the lane's direction there, which jumps at
    every vertex; rotating a bus about its bumper at each jump sweeps its centre sideways at many m/s. The
    rear is taken as the point `length` metres back along the bumper's path (before the first frame, straight
    back along `start_yaw`), as SUMO draws vehicles; centre and heading follow from front and rear.
    front: [n, 2] metres; start_yaw: radians; length: metres.
    """
    back = front[0] - length * np.array([math.cos(start_yaw), math.sin(start_yaw)])
    path = np.concatenate([back[None], front])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    s_front = arc[1:]
    s_rear = s_front - length
    rear = np.stack([np.interp(s_rear, arc, path[:, 0]), np.interp(s_rear, arc, path[:, 1])], axis=1)
    d = front - rear
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return (front + rear) / 2.0, yaw
