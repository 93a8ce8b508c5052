"""Checks of a compiled Scene against its factual base: is what the edits made physically plausible?

- off_map: an inserted or moved agent stands off the map's canvas or more than 10 m from any drivable
  area, walkway or crossing - it is not on the map at all (an error by default, for every agent type);
- off_road: an inserted or moved vehicle stands off the drivable area, a pedestrian off walkways, crossings
  and the drivable area;
- overlap: an inserted or moved agent's box overlaps another box at the prediction instant (newly);
- kinematics: an inserted or moved agent's history exceeds the limits of its category;
- focal_without_lane: the focal agent has no lane node within 5 m any more (after lane edits).
Each problem points at the edit that caused it (`edits[i]`). Each check's severity is configurable per file
(`checks: {off_map: warning, ...}`); `ignore` skips it. A history with NaN or infinite values is always an
error.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import shapely

from xhgp.data.geometry import agent_box, agent_boxes
from xhgp.data.scene import AgentState, Scene
from xhgp.problems import Problem
from xhgp.yaml_source import Source

DEFAULT_SEVERITY = {
    "off_map": "error",
    "overlap": "error",
    "kinematics": "warning",
    "off_road": "warning",
    "focal_without_lane": "warning",
}
LIMITS = {  # category prefix: (max speed m/s, max |acceleration| m/s^2, max |yaw rate| rad/s when moving)
    "human.": (4.0, 5.0, 6.0),
    "vehicle.bicycle": (12.0, 5.0, 2.0),
    "vehicle.": (25.0, 10.0, 2.0),
}
FOCAL_LANE_RADIUS_M = 5.0
OFF_MAP_M = 10.0


class Areas(Protocol):
    """Where agents can be, global frame (`xhgp.data.map_areas.MapAreas`)."""

    def on_canvas(self, xy: np.ndarray) -> bool: ...
    def on_drivable(self, xy: np.ndarray) -> bool: ...
    def on_walkable(self, xy: np.ndarray) -> bool: ...
    def distance_to_map(self, xy: np.ndarray) -> float: ...


def _limits(category: str) -> tuple[float, float, float]:
    return next(v for k, v in LIMITS.items() if category.startswith(k))


def check_scene(
    base: Scene,
    edited: Scene,
    moved: dict[str, int],
    source: Source,
    severity: dict[str, str],
    areas: Areas | None,
    lane_edit: int | None = None,
) -> list[Problem]:
    """Plausibility problems of the agents edits placed or moved (`moved`: agent id -> the edit's index), and
    of the lane graph (`lane_edit`: the last edit that dropped lane nodes), each located at its edit.

    An overlap counts only if the two boxes did not already overlap in the factual `base`.
    """
    levels = {**DEFAULT_SEVERITY, **severity}
    problems: list[Problem] = []

    def report(check: str, message: str, edit: int | None, always: bool = False) -> None:
        level = "error" if always else levels[check]
        if level != "ignore":
            path = ("edits",) if edit is None else ("edits", edit)
            file, line, col = source.where(path)
            problems.append(Problem(file, line, col, path, f"{check}: {message}", severity=level))

    everyone = (edited.focal, *edited.agents)
    boxes = (
        shapely.polygons(agent_boxes(everyone)) if any(a.instance_token in moved for a in everyone) else None
    )
    factual = (base.focal, *base.agents)
    factual_index = {a.instance_token: i for i, a in enumerate(factual)}
    factual_boxes: dict[int, shapely.Polygon] = {}

    def factual_box(i: int) -> shapely.Polygon:
        if i not in factual_boxes:
            factual_boxes[i] = shapely.Polygon(agent_box(factual[i]))
        return factual_boxes[i]

    for i, a in enumerate(everyone):
        if a.instance_token not in moved:
            continue
        edit = moved[a.instance_token]
        name = "focal" if a is edited.focal else a.instance_token[:12]
        h = a.history[a.history_mask]
        if not np.isfinite(h).all() or not np.isfinite(a.heading).all():
            report(
                "kinematics",
                f"{name} has NaN or infinite values in its history: an edit's numbers are out of range",
                edit,
                always=True,
            )
            continue
        if areas is not None:
            problem = _placement_problem(a, name, edited, areas)
            if problem:
                report(*problem, edit)
        for j in np.flatnonzero(shapely.intersects(boxes[i], boxes)):
            b = everyone[j]
            fa, fb = factual_index.get(a.instance_token), factual_index.get(b.instance_token)
            already = fa is not None and fb is not None and factual_box(fa).intersects(factual_box(fb))
            if b is not a and not already:
                other = "focal" if b is edited.focal else b.instance_token[:12]
                report("overlap", f"{name} overlaps {other} at the prediction instant", edit)
        too_fast = _kinematics_problem(a, name, h)
        if too_fast:
            report("kinematics", too_fast, edit)
    if _lane_near_focal(base) and not _lane_near_focal(edited):
        report(
            "focal_without_lane",
            f"no lane node within {FOCAL_LANE_RADIUS_M:g} m of the focal agent any more",
            lane_edit,
        )
    return problems


def _placement_problem(a: AgentState, name: str, edited: Scene, areas: Areas) -> tuple[str, str] | None:
    """(check, message) when the agent stands off the map or off where its kind may be; None when fine."""
    xy = edited.to_global(a.position)
    far = areas.distance_to_map(xy)
    if far > OFF_MAP_M:
        where = "off the map's canvas" if not areas.on_canvas(xy) else f"{far:.0f} m from any road or walkway"
        return "off_map", f"{name} ({a.category}) stands {where} (global {xy[0]:.1f}, {xy[1]:.1f})"
    if a.node_type == "vehicle" and not areas.on_drivable(xy):
        return "off_road", f"{name} stands off the drivable area"
    if a.node_type == "pedestrian" and not (areas.on_walkable(xy) or areas.on_drivable(xy)):
        return "off_road", f"{name} stands off walkways, crossings and the drivable area"
    return None


def _kinematics_problem(a: AgentState, name: str, h: np.ndarray) -> str | None:
    """The message when the agent's valid history `h` [n, 5] exceeds its category's limits; None when not."""
    vmax, amax, wmax = _limits(a.category)
    if len(h) and (
        h[:, 2].max() > vmax
        or np.abs(h[:, 3]).max() > amax
        or np.abs(h[h[:, 2] > 2.0, 4]).max(initial=0) > wmax
    ):
        return (
            f"{name} ({a.category}) exceeds {vmax:g} m/s, {amax:g} m/s^2 or {wmax:g} rad/s: "
            f"max speed {h[:, 2].max():.1f}, |accel| {np.abs(h[:, 3]).max():.1f}, |yaw rate| {np.abs(h[:, 4]).max():.2f}"
        )
    return None


def _lane_near_focal(scene: Scene) -> bool:
    return any(np.min(np.hypot(*n.poses[:, :2].T)) <= FOCAL_LANE_RADIUS_M for n in scene.lanes)
