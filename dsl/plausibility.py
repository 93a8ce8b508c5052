"""Checks of a compiled Scene against its factual base: is what the edits made physically plausible?

- overlap: an inserted or moved agent's box overlaps another box at the prediction instant (newly);
- kinematics: an inserted or moved agent's history exceeds the limits of its category;
- off_road: an inserted or moved vehicle stands off the drivable area;
- focal_without_lane: the focal agent has no lane node within 5 m any more (after lane edits).
Each check's severity is configurable per file (`checks: {overlap: warning, ...}`); `ignore` skips it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely

from dsl.errors import Problem
from dsl.source import Source
from xhgp.data.geometry import agent_box
from xhgp.data.scene import Scene

DEFAULT_SEVERITY = {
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


def _limits(category: str) -> tuple[float, float, float]:
    return next(v for k, v in LIMITS.items() if category.startswith(k))


def check_scene(base: Scene, edited: Scene, moved: set[str], source: Source, severity: dict[str, str],
                on_drivable: Callable[[np.ndarray], bool] | None) -> list[Problem]:  # fmt: skip
    """Plausibility problems of the agents edits placed or moved (`moved` ids), and of the lane graph.

    An overlap counts only if the two boxes did not already overlap in the factual `base`.
    """
    levels = {**DEFAULT_SEVERITY, **severity}
    problems: list[Problem] = []

    def report(check: str, message: str) -> None:
        if levels[check] != "ignore":
            file, line, col = source.where(("edits",))
            problems.append(
                Problem(file, line, col, ("edits",), f"{check}: {message}", severity=levels[check])
            )

    everyone = (edited.focal, *edited.agents)
    changed = [a for a in everyone if a.instance_token in moved]
    boxes = {id(a): shapely.Polygon(agent_box(a)) for a in everyone} if changed else {}
    before = (
        {a.instance_token: shapely.Polygon(agent_box(a)) for a in (base.focal, *base.agents)}
        if changed
        else {}
    )
    for a in changed:
        name = "focal" if a is edited.focal else a.instance_token[:12]
        for b in everyone:
            already = (
                a.instance_token in before
                and b.instance_token in before
                and before[a.instance_token].intersects(before[b.instance_token])
            )
            if b is not a and not already and boxes[id(a)].intersects(boxes[id(b)]):
                other = "focal" if b is edited.focal else b.instance_token[:12]
                report("overlap", f"{name} overlaps {other} at the prediction instant")
        vmax, amax, wmax = _limits(a.category)
        h = a.history[a.history_mask]
        if len(h) and (
            h[:, 2].max() > vmax
            or np.abs(h[:, 3]).max() > amax
            or np.abs(h[h[:, 2] > 2.0, 4]).max(initial=0) > wmax
        ):
            report("kinematics", f"{name} ({a.category}) exceeds {vmax:g} m/s, {amax:g} m/s^2 or {wmax:g} rad/s: "
                   f"max speed {h[:, 2].max():.1f}, |accel| {np.abs(h[:, 3]).max():.1f}, |yaw rate| {np.abs(h[:, 4]).max():.2f}")  # fmt: skip
        if (
            on_drivable is not None
            and a.category.startswith("vehicle.")
            and not on_drivable(edited.to_global(a.position))
        ):
            report("off_road", f"{name} stands off the drivable area")
    near = [n for n in edited.lanes if np.min(np.hypot(*n.poses[:, :2].T)) <= FOCAL_LANE_RADIUS_M]
    if not near:
        report("focal_without_lane", f"no lane node within {FOCAL_LANE_RADIUS_M:g} m of the focal agent")
    return problems
