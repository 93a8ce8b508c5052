"""Consistent derived features for edited or inserted histories: speed, acceleration, yaw rate from positions.

Follows the devkit's definitions at 2 Hz: speed = |dp| / dt against the previous frame, acceleration = dv/dt,
yaw rate = d(heading)/dt. The oldest observed frame has no previous one inside the history; where the
devkit would use the frame before the window, the forward difference stands in (the speed of the next
observed step, acceleration and yaw rate 0), so an edited agent does not seem to start from standstill.
Only observed frames (mask True) are used; unobserved rows stay 0.
"""

from __future__ import annotations

import numpy as np

from xhgp.constants import FRAME_S, wrap_angle

DT = FRAME_S


def derived_history(xy: np.ndarray, heading: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """[5, 5] history (x, y, speed, acceleration, yaw rate) from positions [5, 2], headings [5], mask [5]."""
    n = len(xy)
    out = np.zeros((n, 5))
    out[:, :2] = np.where(mask[:, None], xy, 0.0)
    speed = np.zeros(n)
    for i in range(1, n):
        if mask[i] and mask[i - 1]:
            speed[i] = np.hypot(*(xy[i] - xy[i - 1])) / DT
            out[i, 4] = wrap_angle(heading[i] - heading[i - 1]) / DT
            if i >= 2 and mask[i - 2]:
                out[i, 3] = (speed[i] - speed[i - 1]) / DT
    valid = np.flatnonzero(mask)
    if len(valid) >= 2 and valid[1] == valid[0] + 1:
        speed[valid[0]] = speed[valid[1]]  # forward difference for the oldest observed frame
    out[:, 2] = speed
    return out


def headings_from_motion(xy: np.ndarray, fallback: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Headings [n] (Scene convention: 0 along +y, positive left) along a path of observed frames (all when
    `mask` is None); `fallback` where it stands; 0 at unobserved frames."""
    n = len(xy)
    mask = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    valid = np.flatnonzero(mask)
    pts = xy[valid]
    headings = np.full(len(valid), fallback, dtype=float)
    for i in range(len(valid)):
        a, b = pts[max(i - 1, 0)], pts[min(i + 1, len(valid) - 1)]
        d = b - a
        if np.hypot(*d) > 0.05:
            headings[i] = np.arctan2(-d[0], d[1])
        elif i > 0:
            headings[i] = headings[i - 1]
    out = np.zeros(n)
    out[valid] = headings
    return out
