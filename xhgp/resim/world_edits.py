"""Edits of the simulated world, in SUMO's terms: what a re-simulation applies at the sample's time.

Positions are in the map frame (metres), headings are mathematical yaws (radians, counter-clockwise from +x),
speeds in m/s, as in the nuScenes tables.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RemoveAgent:
    """Take a vehicle or person out of the simulation at the sample's time (its past stays as recorded)."""

    sumo_id: str


@dataclass(frozen=True)
class InsertVehicle:
    """Put a vehicle on the lane under `xy` (its box centre) at the sample's time.

    stopped: it stays at standstill for the whole horizon (a broken-down or parked car); otherwise it starts
    at `speed` (its history's last), which stays its top speed (a slow car stays slow), and SUMO's
    car-following drives it on along its lane, slower where what is ahead asks for it."""

    sumo_id: str
    vtype: str  # a vType of the town (car, truck, bus, moto, bike)
    xy: tuple[float, float]
    yaw: float
    speed: float
    stopped: bool


@dataclass(frozen=True)
class InsertPerson:
    """Put a pedestrian on the footway or crossing under `xy` at the sample's time.

    stopped: it stands there for the whole horizon; otherwise it walks at `speed` along the footway or
    crossing it stands on, in the direction of `yaw` (SUMO's pedestrians keep to footways and crossings)."""

    sumo_id: str
    xy: tuple[float, float]
    yaw: float
    speed: float
    stopped: bool


WorldEdit = RemoveAgent | InsertVehicle | InsertPerson
