"""Cutting the simulation into nuScenes-like scenes: 20 s windows that follow an ego car.

Every agent within `ANNOTATION_RADIUS_M` of the ego is annotated at every 2 Hz sample, as nuScenes'
annotators did (the ego itself is not annotated: it is the `ego_pose`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xhgp.synth.simulate import Track

SAMPLES_PER_SCENE = 40  # 20 s at 2 Hz, like nuScenes
ANNOTATION_RADIUS_M = 80.0
MIN_EGO_TRAVEL_M = 25.0  # an ego that barely moves makes a dull scene


@dataclass(frozen=True)
class SceneWindow:
    """A scene to export: `SAMPLES_PER_SCENE` simulation steps from `start_step`, following `ego_id`."""

    split: str
    name: str  # official nuScenes scene name, e.g. scene-0061
    ego_id: str
    start_step: int

    @property
    def steps(self) -> range:
        return range(self.start_step, self.start_step + SAMPLES_PER_SCENE)


@dataclass(frozen=True)
class Box:
    """One annotation: which track, and its index into the track's arrays."""

    agent_id: str
    index: int


def candidate_windows(
    tracks: dict[str, Track], warmup_step: int, rng: np.random.Generator
) -> list[tuple[str, int]]:
    """One (ego id, start step) per car that drives far enough within a 20 s window, in a seeded order."""
    out = []
    for aid in sorted(tracks):
        track = tracks[aid]
        if track.agent_type.sumo_id != "car":
            continue
        first = max(int(track.steps[0]), warmup_step)
        last = int(track.steps[-1]) - SAMPLES_PER_SCENE + 1
        if last < first:
            continue
        start = int(rng.integers(first, last + 1))
        i = track.index_of(start)
        travel = np.linalg.norm(np.diff(track.xy[i : i + SAMPLES_PER_SCENE], axis=0), axis=1).sum()
        if travel >= MIN_EGO_TRAVEL_M:
            out.append((aid, start))
    order = rng.permutation(len(out))
    return [out[k] for k in order]


def annotate(window: SceneWindow, tracks: dict[str, Track], by_step: dict[int, list[str]]) -> list[list[Box]]:
    """Boxes per sample: every agent but the ego within the annotation radius of the ego."""
    ego = tracks[window.ego_id]
    out = []
    for step in window.steps:
        ego_xy = ego.xy[ego.index_of(step)]
        boxes = []
        for aid in by_step.get(step, []):
            if aid == window.ego_id:
                continue
            track = tracks[aid]
            i = track.index_of(step)
            if np.hypot(*(track.xy[i] - ego_xy)) <= ANNOTATION_RADIUS_M:
                boxes.append(Box(aid, i))
        out.append(boxes)
    return out


def agents_by_step(tracks: dict[str, Track]) -> dict[int, list[str]]:
    """Which tracks exist at each simulation step (ids sorted, so iteration order is stable)."""
    out: dict[int, list[str]] = {}
    for aid in sorted(tracks):
        for step in tracks[aid].steps:
            out.setdefault(int(step), []).append(aid)
    return out
