"""The replay's recorder trims the frames no conversion reads: every later horizon converts exactly as from
the whole track (no SUMO needed: tracks are made up here)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xhgp.resim.worker import FUTURE_STEPS, TRIM_MARGIN, _convert, _needed
from xhgp.synth.agent_types import BY_SUMO_ID


def _track(speeds: list[float], heading_change: float = 0.0) -> list[tuple]:
    """FCD frames (step, x, y, angle, speed) of an agent driving at `speeds` [m/s per 0.5 s step], turning
    by `heading_change` radians a step, rounded as the FCD output is."""
    frames, x, y, yaw = [], 0.0, 0.0, 0.3
    for step, v in enumerate(speeds):
        x, y, yaw = x + 0.5 * v * math.cos(yaw), y + 0.5 * v * math.sin(yaw), yaw + heading_change
        frames.append((step, round(x, 2), round(y, 2), round(90.0 - math.degrees(yaw), 2), round(v, 2)))
    return frames


TRACKS = {
    "drives, waits at a light, drives on": [8.0] * 60 + [0.0] * 120 + [4.0] * 80,
    "creeps in a queue": ([0.0] * 6 + [1.0] * 2) * 30,
    "drives steadily and turns": [11.0] * 200,
}


def _trimmed(frames: list[tuple], step: int, vtype: str, pedestrian: bool) -> list[tuple]:
    """The recorder's trim at `step` (Recorder.trim, on one track)."""
    unread = _needed(frames, step + 1, BY_SUMO_ID[vtype].length, pedestrian)
    return frames[max(unread - TRIM_MARGIN, 0) :]


@pytest.mark.parametrize("name", sorted(TRACKS))
@pytest.mark.parametrize(("vtype", "pedestrian"), [("car", False), ("bus", False), ("ped", True)])
def test_a_horizon_after_a_trim_converts_exactly_as_from_the_whole_track(name, vtype, pedestrian):
    speeds = TRACKS[name] if not pedestrian else [min(v, 1.4) for v in TRACKS[name]]
    track = _track(speeds, heading_change=0.02 if "turns" in name else 0.0)
    last = len(track) - FUTURE_STEPS - 1
    trimmed_somewhere = False
    for trim_step in range(20, last, 20):
        past = track[: trim_step + 1]
        kept = _trimmed(past, trim_step, vtype, pedestrian)
        trimmed_somewhere |= len(kept) < len(past)
        for query_step in (trim_step, trim_step + 7, trim_step + 19):
            if query_step > last:
                continue
            steps = range(query_step + 1, query_step + 1 + FUTURE_STEPS)
            whole = track[: query_step + 1 + FUTURE_STEPS]
            after = kept + track[trim_step + 1 : query_step + 1 + FUTURE_STEPS]
            a = _convert(whole, vtype, steps, pedestrian)
            b = _convert(after, vtype, steps, pedestrian)
            for field in ("xy", "yaw", "speed"):
                np.testing.assert_array_equal(
                    getattr(a, field), getattr(b, field), err_msg=f"{field} at {query_step}"
                )
    assert trimmed_somewhere, "the test must exercise a trim"
