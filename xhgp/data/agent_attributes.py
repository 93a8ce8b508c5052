"""nuScenes' attribute of an agent now (`sample_annotation.attribute_tokens`): whether a standing vehicle is
parked or stopped with an intent to move, whether a bicycle has a rider, whether a pedestrian walks.

A standing car's history cannot say whether it will stay: a parked car and the head of a queue waiting at a
light look alike for 2 s. The attribute can - on the town's train split 6 % of the standing vehicles
annotated `vehicle.parked` have driven off 6 s later against 42 % of those annotated `vehicle.stopped`
(benchmarks/investigations/standing_vehicles_by_attribute.py) - and a detector gives it from the sensors
(nuScenes' detection challenge scores it: mAAE), so a predictor may read it at the prediction instant. The
graph carries each agent's attribute as a code (`attribute_code`; 0 unknown), which
`model.leader_sees_attribute` reads.
"""

from __future__ import annotations

# The devkit's eight attribute names (its `attribute` table), with its descriptions.
ATTRIBUTES = (
    ("vehicle.moving", "Vehicle is moving."),
    (
        "vehicle.stopped",
        "Vehicle, with a driver/rider in/on it, is currently stationary but has an intent to move.",
    ),
    (
        "vehicle.parked",
        "Vehicle is stationary (usually for longer duration) with no immediate intent to move.",
    ),
    ("cycle.with_rider", "There is a rider on the bicycle or motorcycle."),
    ("cycle.without_rider", "There is NO rider on the bicycle or motorcycle."),
    ("pedestrian.sitting_lying_down", "The human is sitting or lying down."),
    ("pedestrian.standing", "The human is standing."),
    ("pedestrian.moving", "The human is moving."),
)
ATTRIBUTE_NAMES = tuple(name for name, _ in ATTRIBUTES)
UNKNOWN = ""  # an annotation without an attribute, or an agent whose attribute nobody gave
ATTRIBUTE_CODES = len(ATTRIBUTE_NAMES) + 1  # 0 unknown, then the names in order
MOVING_NOW_MPS = 0.5  # an agent rebuilt by an edit moves now when faster than this


def attribute_code(name: str) -> int:
    """0 for an unknown attribute, else 1 + its index in ATTRIBUTE_NAMES."""
    return ATTRIBUTE_NAMES.index(name) + 1 if name in ATTRIBUTE_NAMES else 0


def check_attribute(name: str, category: str) -> str | None:
    """Why `name` cannot be the attribute of an agent of `category` (None: it can)."""
    if name not in ATTRIBUTE_NAMES:
        return f"unknown attribute {name!r}: one of {', '.join(ATTRIBUTE_NAMES)}"
    kind = _kind(category)
    if not name.startswith(kind + "."):
        allowed = [a for a in ATTRIBUTE_NAMES if a.startswith(kind + ".")]
        return f"attribute {name!r} is not one a {category} can have: one of {', '.join(allowed)}"
    return None


def attribute_after_motion(attribute: str, category: str, moving: bool) -> str:
    """The attribute of an agent whose motion an edit made or rebuilt (`attribute` what it had, "" for a
    new one): a vehicle or pedestrian that moves now is `*.moving`; one that stands keeps a standing
    attribute it had (parked, stopped, standing) and is otherwise `vehicle.stopped` /
    `pedestrian.standing`; a cycle keeps its rider attribute (a new one has a rider)."""
    kind = _kind(category)
    if kind == "cycle":
        return attribute if attribute.startswith("cycle.") else "cycle.with_rider"
    if moving:
        return f"{kind}.moving"
    if attribute.startswith(kind + ".") and attribute != f"{kind}.moving":
        return attribute
    return "vehicle.stopped" if kind == "vehicle" else "pedestrian.standing"


def standing_attribute(category: str) -> str | None:
    """What an agent inserted standing for good is annotated as: `vehicle.parked` for a vehicle (the
    re-simulator keeps it standing over the whole horizon: no intent to move), None (from its motion) for
    the others."""
    return "vehicle.parked" if _kind(category) == "vehicle" else None


def _kind(category: str) -> str:
    """The attribute family of a nuScenes category: vehicle, cycle or pedestrian."""
    if category.startswith("human.") or category.startswith("pedestrian"):
        return "pedestrian"
    if "bicycle" in category or "motorcycle" in category:
        return "cycle"
    return "vehicle"
