"""How the vehicles standing now in a packed split move over the next 6 s, and whether a leader-motion
target that waits and then accelerates would describe them better than the constant acceleration the
leader-motion loss fits (`leader_motion_loss.constant_acceleration`): the share that drives off, when they
start, and their speed at 6 s as recorded, under the constant fit and under the best wait-then-accelerate
fit (least squares over the 12 steps, the wait on a 0.25 s grid).

    python benchmarks/investigations/standing_starts.py ~/.cache/xhgp/scenes/v1.0-trainval-train-*/ --every 2
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from xhgp.constants import FRAME_S, FUTURE_FRAMES
from xhgp.errors import UserError
from xhgp.graph_schema import AGENT_SHAPE, VEHICLE
from xhgp.model.car_following import LEADER_MAX_ACCELERATION
from xhgp.model.leader_motion_loss import constant_acceleration
from xhgp.packed_graphs import PackedSplit

STANDING_MPS = 0.5
DRIVES_OFF_M = 2.0  # a standing vehicle that covers more than this by 6 s drives off
STARTED_M = 0.5  # ... and has started once it has covered this
SPEED = 2  # the speed column of an agent's history frame


def travelled(split: PackedSplit, every: int) -> tuple[np.ndarray, np.ndarray]:
    """(speed now [N] m/s, distance covered by each future step [N, 12] m) of every vehicle observed now
    whose future is known at every step, in every `every`-th graph."""
    speeds, distances = [], []
    for i in range(0, len(split), every):
        vehicles = split[i][VEHICLE]
        future = vehicles.future.numpy()
        history = vehicles.x.view(-1, *AGENT_SHAPE).numpy()
        known = np.isfinite(future).all((1, 2)) & vehicles.mask.numpy()[:, -1]
        for j in np.nonzero(known)[0]:
            points = np.concatenate([history[j, -1:, :2], future[j]])
            distances.append(np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
            speeds.append(history[j, -1, SPEED])
    return np.array(speeds), np.array(distances).reshape(-1, FUTURE_FRAMES)


def wait_then_accelerate(distance: np.ndarray, speed: float, t: np.ndarray) -> tuple[float, float]:
    """(wait s, acceleration m/s^2 within [0, LEADER_MAX_ACCELERATION]) of the least-squares fit of
    d(t) = v t + a (t - wait)+^2 / 2 to `distance` [12] m at times `t` [12] s."""
    best = (np.inf, 0.0, 0.0)
    for wait in np.arange(0.0, FUTURE_FRAMES * FRAME_S, 0.25):
        basis = 0.5 * np.clip(t - wait, 0.0, None) ** 2
        a = float(
            np.clip(basis @ (distance - speed * t) / max(basis @ basis, 1e-9), 0, LEADER_MAX_ACCELERATION)
        )
        error = float(((speed * t + a * basis - distance) ** 2).mean())
        best = min(best, (error, wait, a))
    return best[1], best[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("packed", help="a packed split's directory (the one holding packed.pt)")
    parser.add_argument("--every", type=int, default=2, help="every n-th graph of the split")
    args = parser.parse_args()
    try:
        split = PackedSplit(args.packed)
    except UserError as exc:
        parser.error(str(exc))
    speeds, distances = travelled(split, args.every)
    t = np.arange(1, FUTURE_FRAMES + 1) * FRAME_S
    standing = speeds < STANDING_MPS
    d, v = distances[standing], speeds[standing]
    off = d[:, -1] > DRIVES_OFF_M
    print(
        f"{len(speeds)} vehicles with known futures, {standing.sum()} standing now; {off.mean():.0%} drive off"
    )
    start = np.array([t[np.argmax(x > STARTED_M)] for x in d[off]])
    print(
        f"  those that drive off start at (s, 10/25/50/75/90 %): {np.quantile(start, [0.1, 0.25, 0.5, 0.75, 0.9])}"
    )
    last = t[-1]
    constant = constant_acceleration(
        torch.from_numpy(d[off, -1] - d[off, 0]), torch.from_numpy(v[off])
    ).numpy()
    fits = np.array([wait_then_accelerate(x, s, t) for x, s in zip(d[off], v[off], strict=True)])
    recorded_6s = (d[off, -1] - d[off, -2]) / FRAME_S
    constant_6s = np.clip(v[off] + constant * last, 0, None)
    waited_6s = v[off] + fits[:, 1] * np.clip(last - fits[:, 0], 0, None)
    rmse_constant = np.sqrt(
        ((v[off, None] * t + 0.5 * constant[:, None] * t**2 - d[off]) ** 2).mean(1)
    ).mean()
    basis = 0.5 * np.clip(t[None] - fits[:, :1], 0, None) ** 2
    rmse_waited = np.sqrt(((v[off, None] * t + fits[:, 1:] * basis - d[off]) ** 2).mean(1)).mean()
    print(
        f"  speed at 6 s: recorded {recorded_6s.mean():.2f}, constant fit {constant_6s.mean():.2f}, "
        f"wait-then-accelerate fit {waited_6s.mean():.2f} m/s (median wait {np.median(fits[:, 0]):.2f} s)"
    )
    print(
        f"  distance error over the 12 steps (RMSE): constant {rmse_constant:.2f} m, wait-then-accelerate "
        f"{rmse_waited:.2f} m"
    )


if __name__ == "__main__":
    main()
