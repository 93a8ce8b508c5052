"""A user's own predictor: constant acceleration along the focal lane, one mode per lane branch ahead.

Run it like any predictor (docs/predictors.md):

    xhgp cf run scenarios/paper/*.yaml --predictor xhgp-town \\
        --predictor examples.constant_acceleration:ConstantAcceleration

The focal agent keeps its current speed and acceleration (it stops rather than reverses, and never goes
above SPEED_CAP_MPS) and follows the lane graph from the lane node it starts on: one mode per distinct path
through the successor edges (at most MAX_MODES), all equally likely. It reads the Scene only, so it reacts
to lane edits and to edits of the focal agent's own history, not to other agents.
"""

from __future__ import annotations

import numpy as np

from xhgp.inference import Capability, InferenceInput, Prediction

HORIZON = np.arange(1, 13) * 0.5  # [12] s, the 2 Hz future grid
SPEED_CAP_MPS = 20.0
MAX_MODES = 6


class ConstantAcceleration:
    name = "const-accel-lane"
    capabilities = frozenset[Capability]()  # modes and probabilities only
    identity = "examples/constant_acceleration.py v1"

    def predict(self, inputs: list[InferenceInput], seed: int) -> list[Prediction]:
        return [self._one(i.scene, seed) for i in inputs]

    def _one(self, scene, seed: int) -> Prediction:
        speed, accel = float(scene.focal.history[-1, 2]), float(scene.focal.history[-1, 3])
        t_stop = -speed / accel if accel < 0 else np.inf
        t = np.minimum(HORIZON, t_stop)
        travelled = np.minimum(speed * t + 0.5 * accel * t**2, SPEED_CAP_MPS * HORIZON)  # [12] m
        paths = self._lane_paths(scene, float(travelled[-1]))
        modes = np.stack([_along(p, travelled) for p in paths])  # [K, 12, 2] m, agent frame
        probabilities = np.full(len(modes), 1.0 / len(modes))
        return Prediction.of_modes(scene.token, seed, modes, scene.to_global(modes), probabilities)

    def _lane_paths(self, scene, length: float) -> list[np.ndarray]:
        """Centre lines [n, 2] from the start node along successor edges, each at least `length` long."""
        lanes = scene.lanes
        if not lanes:
            return [np.array([[0.0, 0.0], [0.0, max(length, 1.0)]])]  # no lanes: straight ahead
        start = min(range(len(lanes)), key=lambda i: np.hypot(*lanes[i].poses[:, :2].T).min())
        done, todo = [], [([start], lanes[start].poses[:, :2])]
        while todo and len(done) < MAX_MODES:
            nodes, line = todo.pop(0)
            nexts = [s for s in lanes[nodes[-1]].successors if s not in nodes]
            if _length(line) >= length or not nexts:
                done.append(line)
                continue
            todo += [([*nodes, s], np.concatenate([line, lanes[s].poses[:, :2]])) for s in nexts]
        return done or [todo[0][1]]


def _length(line: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())


def _along(line: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """Points [12, 2] at `distances` along `line`, starting from its point nearest the agent (extrapolated
    straight beyond its end)."""
    line = line[int(np.argmin(np.hypot(*line.T))) :]
    if len(line) < 2:
        line = np.array([[0.0, 0.0], [0.0, 1.0]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    end_dir = (line[-1] - line[-2]) / max(np.linalg.norm(line[-1] - line[-2]), 1e-9)
    inside = np.stack([np.interp(distances, s, line[:, 0]), np.interp(distances, s, line[:, 1])], axis=1)
    beyond = line[-1] + np.maximum(distances - s[-1], 0.0)[:, None] * end_dir
    return np.where((distances > s[-1])[:, None], beyond, inside)
