"""The devkit's physics baselines as predictors: `physics:cv` (ConstantVelocityHeading) and `physics:oracle`
(PhysicsOracle).

The devkit's baselines read an agent's kinematics from the dataset by token, so they could only ever see
the recorded scene. These predictors read the same kinematics off the (possibly edited) Scene - the focal
agent's pose now, and its speed, acceleration and yaw rate in the last history frame, which extraction takes
from the same `PredictHelper` calls with NaN as 0 - and call the devkit's own path functions on them, in the
global frame as the devkit does. On a factual Scene they give the devkit's predictions exactly
(tests/inference/test_physics_predictor.py); an edit of the focal agent's own history reaches them, an edit
of any other agent or of the lanes does not.

Deterministic: one mode with probability 1, the same at every run seed, so their noise floor is 0 and any
change counts as beyond it. The oracle picks, of its four paths, the one closest to the Scene's recorded
future (the factual future, also on a counterfactual Scene): it is an upper bound, not a predictor a car
could run.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from nuscenes.prediction.models.physics import (
    _constant_acceleration_and_heading,
    _constant_magnitude_accel_and_yaw_rate,
    _constant_speed_and_yaw_rate,
    _constant_velocity_heading_from_kinematics,
)

from xhgp.constants import FRAME_S, HORIZON_S
from xhgp.data.scene import Scene
from xhgp.inference.predict import InferenceInput
from xhgp.inference.prediction import Prediction

SAMPLE_HZ = round(1 / FRAME_S)  # the devkit's `sampled_at`
PHYSICS_KINDS = {"cv": "ConstantVelocityHeading", "oracle": "PhysicsOracle"}


def kinematics(scene: Scene) -> tuple:
    """The devkit's KinematicsData of the focal agent now, global frame: (x, y, vx, vy, ax, ay, speed,
    yaw rate, acceleration, yaw)."""
    x, y = scene.focal.translation
    yaw = scene.focal.global_yaw
    speed, acceleration, yaw_rate = (float(v) for v in np.nan_to_num(scene.focal.history[-1, 2:5]))
    hx, hy = np.cos(yaw), np.sin(yaw)
    return (
        x,
        y,
        speed * hx,
        speed * hy,
        acceleration * hx,
        acceleration * hy,
        speed,
        yaw_rate,
        acceleration,
        yaw,
    )


def _oracle(k: tuple, scene: Scene) -> np.ndarray:
    truth = scene.to_global(scene.focal.future)
    paths = [
        f(k, HORIZON_S, SAMPLE_HZ)
        for f in (
            _constant_acceleration_and_heading,
            _constant_magnitude_accel_and_yaw_rate,
            _constant_speed_and_yaw_rate,
            _constant_velocity_heading_from_kinematics,
        )
    ]
    return min(
        paths, key=lambda p: np.linalg.norm(np.asarray(p) - truth, ord="fro")
    )  # the devkit's order on ties


class PhysicsPredictor:
    """`PhysicsPredictor("cv")` or `PhysicsPredictor("oracle")`: one mode [1, 12, 2], probability 1."""

    kind = "physics"
    capabilities: frozenset = frozenset()

    def __init__(self, which: str) -> None:
        if which not in PHYSICS_KINDS:
            raise ValueError(
                f"physics:{which}: choose one of {', '.join('physics:' + k for k in PHYSICS_KINDS)}"
            )
        self.which = which
        self.name = f"physics-{which}"
        self.identity = f"nuscenes-devkit {PHYSICS_KINDS[which]}"

    def predict_one(self, scene: Scene, seed: int) -> Prediction:
        k = kinematics(scene)
        if self.which == "cv":
            path = _constant_velocity_heading_from_kinematics(k, HORIZON_S, SAMPLE_HZ)
        else:
            path = _oracle(k, scene)
        path = np.asarray(path, np.float64)[None]
        return Prediction.of_modes(scene.token, seed, scene.to_local(path), path, np.ones(1))

    def predict(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        return [self.predict_one(i.scene, seed if i.seed is None else i.seed) for i in inputs]
