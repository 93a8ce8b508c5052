"""Seeded traffic demand for the town: vehicle trips, some with stops, and pedestrian walks.

SUMO routes the trips itself (shortest paths at departure), so the only randomness is ours, drawn from one
`numpy.random.Generator`: the same seed gives the same demand file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from xhgp.synth.agent_types import PEDESTRIAN, VEHICLE_TYPES
from xhgp.synth.sumo_tools import require_sumolib

if TYPE_CHECKING:
    from sumolib.net.edge import Edge


@dataclass(frozen=True)
class DemandSettings:
    """Rates in agents per second over the whole town; durations in seconds."""

    end_s: float = 600.0
    vehicles_per_s: float = 0.8
    pedestrians_per_s: float = 0.8
    stop_probability: float = 0.04  # a vehicle makes a roadside stop (delivery, drop-off)
    stop_duration_s: tuple[float, float] = (20.0, 90.0)
    parked_probability: float = 0.015  # a vehicle parks on the kerb lane for several minutes
    parked_duration_s: tuple[float, float] = (200.0, 600.0)


def _poisson_departures(rng: np.random.Generator, rate: float, end_s: float) -> np.ndarray:
    n = rng.poisson(rate * end_s)
    return np.round(np.sort(rng.uniform(0.0, end_s, size=n)), 1)


def write_demand(net_path: Path, out_path: Path, seed: int, settings: DemandSettings) -> int:
    """Write a SUMO route file of trips and person walks; returns the number of agents in it."""
    sumolib = require_sumolib()
    net = sumolib.net.readNet(str(net_path))
    rng = np.random.default_rng(seed)
    normal = sorted((e for e in net.getEdges() if e.getFunction() == ""), key=lambda e: e.getID())

    def edges_for(vclass: str) -> list:
        return [e for e in normal if any(lane.allows(vclass) for lane in e.getLanes())]

    def departs(edge: Edge, vclass: str) -> bool:  # traffic can leave it (not the last stretch to a dead end)
        return any(c.getToLane().allows(vclass) for lane in edge.getLanes() for c in lane.getOutgoing())

    def arrives(
        edge: Edge, vclass: str
    ) -> bool:  # traffic can reach it (not the first stretch from a dead end)
        return any(lane.allows(vclass) for e in edge.getIncoming() for lane in e.getLanes())

    # A kerb stop goes on the rightmost vehicle lane of a multi-lane road (traffic passes in the next lane;
    # on a one-lane street it would block everyone behind for minutes).
    stop_edges = [
        e
        for e in edges_for("passenger")
        if e.getLength() > 60.0
        and "." not in e.getID()
        and sum(lane.allows("passenger") for lane in e.getLanes()) >= 2
    ]
    shares = np.array([t.share for t in VEHICLE_TYPES])
    shares = shares / shares.sum()

    items: list[tuple[float, str]] = []
    for i, depart in enumerate(_poisson_departures(rng, settings.vehicles_per_s, settings.end_s)):
        vtype = VEHICLE_TYPES[int(rng.choice(len(VEHICLE_TYPES), p=shares))]
        origins = [e for e in edges_for(vtype.vclass) if departs(e, vtype.vclass)]
        destinations = [e for e in edges_for(vtype.vclass) if arrives(e, vtype.vclass)]
        src, dst = int(rng.integers(len(origins))), int(rng.integers(len(destinations)))
        if origins[src].getID() == destinations[dst].getID():
            dst = (dst + 1) % len(destinations)
        stop = ""
        u = rng.uniform()
        if vtype.vclass == "passenger" and u < settings.stop_probability + settings.parked_probability:
            lo, hi = settings.stop_duration_s if u < settings.stop_probability else settings.parked_duration_s
            edge = stop_edges[int(rng.integers(len(stop_edges)))]
            lane = next(lane for lane in edge.getLanes() if lane.allows("passenger"))
            pos = float(rng.uniform(25.0, edge.getLength() - 25.0))
            stop = (
                f'\n    <stop lane="{lane.getID()}" endPos="{pos:.1f}" '
                f'duration="{rng.uniform(lo, hi):.0f}" parking="false"/>\n  '
            )
        trip = (
            f'  <trip id="{vtype.sumo_id}{i}" type="{vtype.sumo_id}" depart="{depart:.1f}" '
            f'from="{origins[src].getID()}" to="{destinations[dst].getID()}" '
            f'departLane="best" departSpeed="max">{stop}</trip>'
        )
        items.append((depart, trip))

    walk_edges = edges_for("pedestrian")
    for i, depart in enumerate(_poisson_departures(rng, settings.pedestrians_per_s, settings.end_s)):
        src, dst = rng.choice(len(walk_edges), size=2, replace=False)
        speed = float(rng.uniform(1.0, 1.5))
        items.append(
            (
                depart,
                f'  <person id="ped{i}" type="{PEDESTRIAN.sumo_id}" depart="{depart:.1f}">\n'
                f'    <walk from="{walk_edges[src].getID()}" to="{walk_edges[dst].getID()}" speed="{speed:.2f}"/>\n'
                "  </person>",
            )
        )
    items.sort(key=lambda item: item[0])  # SUMO wants departures in order; sort is stable
    out_path.write_text("<routes>\n" + "\n".join(text for _, text in items) + "\n</routes>\n")
    return len(items)
