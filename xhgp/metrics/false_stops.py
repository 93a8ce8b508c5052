"""False stops: how much a predictor stops where traffic does not.

On the samples whose true future (recorded, or re-simulated) still drives faster than `MOVING_MPS` at 6 s:

- stop_probability: the mean probability of the modes slower than `STOPPED_MPS` at 6 s;
- top_mode_stops: the share of samples whose most likely mode is slower than `STOPPED_MPS` at 6 s;
- top_speed_error: the mean of (most likely mode's speed at 6 s - the true speed at 6 s), m/s (negative:
  too slow).

and, on every sample, how well the predicted chance of having stopped matches what the true cars do
(`StoppingCalibration`): a model that slows everywhere predicts more stopping than the truth shows, while a
model that hedges where the scene cannot tell (a queue at a light whose state the graph does not carry) has
false stops and still matches it.

A speed at 6 s is the distance covered over the last 0.5 s step divided by 0.5 s, so any frame works
(agent or global coordinates) as long as modes and truth share it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from xhgp.constants import FRAME_S, MOVING_MPS, STOPPED_MPS


@dataclass(frozen=True)
class FalseStops:
    """The three figures above over `samples` moving-car samples (NaN when there are none)."""

    samples: int
    stop_probability: float
    top_mode_stops: float
    top_speed_error: float


@dataclass(frozen=True)
class StoppingCalibration:
    """Over `samples` samples: stopping_predicted, the mean probability of the modes slower than
    `STOPPED_MPS` at 6 s; stopping_recorded, the share of true futures that slow; stopping_brier, the mean
    squared difference of the two per sample (0 is perfect; predicting the recorded share everywhere scores
    share x (1 - share)). NaN when there are no samples."""

    samples: int
    stopping_predicted: float
    stopping_recorded: float
    stopping_brier: float


def speed_at_end(trajectories: np.ndarray) -> np.ndarray:
    """[...] m/s over the last 0.5 s step of trajectories [..., T, 2] (metres, any frame)."""
    return np.linalg.norm(trajectories[..., -1, :] - trajectories[..., -2, :], axis=-1) / FRAME_S


def false_stops(
    modes: list[np.ndarray] | np.ndarray, probabilities: list[np.ndarray] | np.ndarray, futures: np.ndarray
) -> FalseStops:
    """modes: per sample [K, 12, 2]; probabilities: per sample [K]; futures [N, 12, 2] the true futures, in
    the modes' frame (metres)."""
    futures = np.asarray(futures, dtype=float)
    moving = speed_at_end(futures) > MOVING_MPS
    if not moving.any():
        return FalseStops(0, math.nan, math.nan, math.nan)
    stop_p, top_stops, errors = [], [], []
    for i in np.flatnonzero(moving):
        m = np.asarray(modes[i], dtype=float)
        p = np.asarray(probabilities[i], dtype=float)
        speeds = speed_at_end(m)
        top = int(np.argmax(p))
        stop_p.append(float(p[speeds < STOPPED_MPS].sum() / max(p.sum(), 1e-12)))
        top_stops.append(bool(speeds[top] < STOPPED_MPS))
        errors.append(float(speeds[top] - speed_at_end(futures[i])))
    return FalseStops(
        int(moving.sum()), float(np.mean(stop_p)), float(np.mean(top_stops)), float(np.mean(errors))
    )


def stopping_calibration(
    modes: list[np.ndarray] | np.ndarray, probabilities: list[np.ndarray] | np.ndarray, futures: np.ndarray
) -> StoppingCalibration:
    """modes: per sample [K, 12, 2]; probabilities: per sample [K]; futures [N, 12, 2] the true futures, in
    the modes' frame (metres)."""
    futures = np.asarray(futures, dtype=float)
    if len(futures) == 0:
        return StoppingCalibration(0, math.nan, math.nan, math.nan)
    predicted = np.array(
        [
            np.asarray(p, dtype=float)[speed_at_end(np.asarray(m, dtype=float)) < STOPPED_MPS].sum()
            / max(float(np.sum(p)), 1e-12)
            for m, p in zip(modes, probabilities, strict=True)
        ]
    )
    predicted = predicted.clip(0.0, 1.0)  # float32 probabilities may sum a hair above 1
    recorded = (speed_at_end(futures) < STOPPED_MPS).astype(float)
    return StoppingCalibration(
        len(futures),
        float(predicted.mean()),
        float(recorded.mean()),
        float(((predicted - recorded) ** 2).mean()),
    )
