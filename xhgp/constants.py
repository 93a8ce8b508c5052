"""The project's shared constants, defined once: time grid, horizons, splits, scene extent, angle wrapping.

Everything above the data layer imports these instead of writing 0.5, 12 or the split names again.
"""

from __future__ import annotations

import numpy as np

FRAME_S = 0.5  # nuScenes samples at 2 Hz
FRAME_US = 500_000
HISTORY_FRAMES = 5  # the current frame and 4 past ones: 2 s
FUTURE_FRAMES = 12  # 6 s
HORIZON_S = FUTURE_FRAMES * FRAME_S
STOPPED_MPS = 1.0  # slower than this at 6 s, a mode (or a true car) has stopped (the false-stop measures)
MOVING_MPS = 5.0  # faster than this at 6 s, a true car still drives on

MEASURED_SPLITS = ("val", "train_val", "mini_val")  # the lab scores on these: never trained on
PREDICTION_SPLITS = ("mini_train", "mini_val", "train", "train_val", "val")

# The region of a Scene in the focal agent's frame: x_min, x_max (right +), y_min, y_max (ahead +), metres.
SCENE_EXTENT = (-50.0, 50.0, -20.0, 80.0)


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angles (radians, scalar or array) wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def future_times() -> np.ndarray:
    """[12] the future frame times, 0.5 s ... 6 s."""
    return np.arange(1, FUTURE_FRAMES + 1) * FRAME_S


# Cached Scenes' gzip level: zlib's default, 1.7 % larger than level 9 in half the time (benchmarks/README.md).
GZIP_LEVEL = 6


def history_times() -> np.ndarray:
    """[5] the history frame times, -2 s ... 0 s (oldest first)."""
    return np.arange(-(HISTORY_FRAMES - 1), 1) * FRAME_S
