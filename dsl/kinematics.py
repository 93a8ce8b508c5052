"""Consistent derived features for edited or inserted histories: speed, acceleration, yaw rate from positions.

Follows the devkit's definitions at 2 Hz: speed = |dp| / dt against the previous frame, acceleration = dv/dt,
yaw rate = d(heading)/dt; 0 where there is no previous observed frame (the devkit returns NaN there).
"""

from __future__ import annotations

import numpy as np

DT = 0.5


def derived_history(xy: np.ndarray, heading: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """[5, 5] history (x, y, speed, acceleration, yaw rate) from positions [5, 2], headings [5], mask [5]."""
    n = len(xy)
    out = np.zeros((n, 5))
    out[:, :2] = np.where(mask[:, None], xy, 0.0)
    speed = np.zeros(n)
    for i in range(1, n):
        if mask[i] and mask[i - 1]:
            speed[i] = np.hypot(*(xy[i] - xy[i - 1])) / DT
            out[i, 4] = np.remainder(heading[i] - heading[i - 1] + np.pi, 2 * np.pi) - np.pi
            out[i, 4] /= DT
            if i >= 2 and mask[i - 2]:
                out[i, 3] = (speed[i] - speed[i - 1]) / DT
    out[:, 2] = speed
    return out


def headings_from_motion(xy: np.ndarray, fallback: float) -> np.ndarray:
    """Headings [n] (Scene convention: 0 along +y, positive left) along a path; `fallback` where it stands."""
    n = len(xy)
    out = np.full(n, fallback, dtype=float)
    for i in range(n):
        a, b = xy[max(i - 1, 0)], xy[min(i + 1, n - 1)]
        d = b - a
        if np.hypot(*d) > 0.05:
            out[i] = np.arctan2(-d[0], d[1])
        elif i > 0:
            out[i] = out[i - 1]
    return out
