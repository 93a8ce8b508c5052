"""The town's road users: SUMO vehicle types and the nuScenes categories they are annotated as."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AgentType:
    """One SUMO vType. Sizes in metres; `share` is the fraction of generated vehicles (pedestrians apart)."""

    sumo_id: str
    vclass: str
    category: str  # nuScenes category name
    length: float
    width: float
    height: float
    share: float
    max_speed: float  # m/s
    decel: float  # m/s^2, SUMO's usual (not emergency) braking; its 4.5 default for cars is harsh


AGENT_TYPES: tuple[AgentType, ...] = (
    AgentType("car", "passenger", "vehicle.car", 4.6, 1.9, 1.6, 0.66, 16.0, 3.5),
    AgentType("truck", "truck", "vehicle.truck", 8.0, 2.5, 3.3, 0.05, 13.0, 3.0),
    AgentType("bus", "bus", "vehicle.bus.rigid", 11.5, 2.55, 3.2, 0.03, 13.0, 3.0),
    AgentType("moto", "motorcycle", "vehicle.motorcycle", 2.1, 0.8, 1.5, 0.08, 16.0, 4.0),
    AgentType("bike", "bicycle", "vehicle.bicycle", 1.8, 0.65, 1.7, 0.18, 6.0, 2.5),
    AgentType("ped", "pedestrian", "human.pedestrian.adult", 0.72, 0.67, 1.76, 0.0, 1.6, 2.0),
)
BY_SUMO_ID = {t.sumo_id: t for t in AGENT_TYPES}
VEHICLE_TYPES = tuple(t for t in AGENT_TYPES if t.vclass != "pedestrian")
PEDESTRIAN = BY_SUMO_ID["ped"]


CATEGORY_DESCRIPTIONS = {
    "vehicle.car": "Vehicle designed primarily for personal use, e.g. sedans, hatch-backs, wagons, vans.",
    "vehicle.truck": "Vehicles primarily designed to haul cargo including pick-ups, lorrys, trucks.",
    "vehicle.bus.rigid": "Rigid bus, not articulated.",
    "vehicle.motorcycle": "Gasoline or electric powered 2-wheeled vehicle designed to move rapidly.",
    "vehicle.bicycle": "Human or electric powered 2-wheeled vehicle designed to travel at lower speeds.",
    "human.pedestrian.adult": "Adult subcategory.",
}


def vtypes_xml() -> str:
    """SUMO additional file declaring every vType (sizes, classes, speed limits)."""
    rows = []
    for t in AGENT_TYPES:
        # No sideways sliding at standstill during SUMO's timed lane changes (lcMaxSpeedLatStanding).
        extra = f' decel="{t.decel}" lcMaxSpeedLatStanding="0"' if t.vclass != "pedestrian" else ""
        rows.append(
            f'  <vType id="{t.sumo_id}" vClass="{t.vclass}" length="{t.length}" width="{t.width}" '
            f'height="{t.height}" maxSpeed="{t.max_speed}"{extra}/>'
        )
    return "<additional>\n" + "\n".join(rows) + "\n</additional>\n"
