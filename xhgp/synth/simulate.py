"""Running SUMO at 0.5 s steps and reading its FCD output into per-agent tracks.

SUMO's FCD gives a vehicle's *front bumper* and a navigational angle (0 = north, clockwise); tracks store
the box centre and the mathematical yaw (counter-clockwise from +x), as nuScenes annotations do.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xhgp.synth.agent_types import BY_SUMO_ID, AgentType
from xhgp.synth.sumo_tools import run_sumo_tool

STEP_S = 0.5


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


def run_simulation(net: Path, routes: Path, vtypes: Path, fcd: Path, end_s: float, seed: int) -> None:
    """Simulate `end_s` seconds at 0.5 s steps, writing floating-car data to `fcd`."""
    run_sumo_tool(
        "sumo",
        [
            "--net-file",
            net.name,
            "--route-files",
            routes.name,
            "--additional-files",
            vtypes.name,
            "--step-length",
            str(STEP_S),
            "--end",
            str(end_s),
            "--fcd-output",
            fcd.name,
            "--seed",
            str(seed),
            "--no-step-log",
            "--no-warnings",
            "--time-to-teleport",
            "-1",
            "--ignore-route-errors",
            "--pedestrian.model",
            "striping",
            "--collision.action",
            "none",
        ],
        cwd=net.parent,
    )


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
            yaw = math.radians(90.0 - float(agent.get("angle")))
            rows.setdefault(aid, []).append((step, x, y, yaw, float(agent.get("speed"))))
        elem.clear()

    tracks: dict[str, Track] = {}
    for aid, data in rows.items():
        agent_type = BY_SUMO_ID[types[aid]]
        arr = np.asarray(data, dtype=np.float64)
        steps = arr[:, 0].astype(np.int64)
        yaw = np.unwrap(arr[:, 3])
        yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
        xy = arr[:, 1:3].copy()
        if agent_type.vclass != "pedestrian":  # front bumper -> box centre
            half = agent_type.length / 2.0
            xy[:, 0] -= half * np.cos(yaw)
            xy[:, 1] -= half * np.sin(yaw)
        breaks = np.flatnonzero(np.diff(steps) != 1) + 1
        for k, idx in enumerate(np.split(np.arange(len(steps)), breaks)):
            key = aid if k == 0 else f"{aid}#{k}"
            tracks[key] = Track(key, agent_type, steps[idx], xy[idx], yaw[idx], arr[idx, 4])
    return tracks
