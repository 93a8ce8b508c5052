"""How often a car creeping in a queue stops again within 6 s, by what it and the car in front of it do now,
on two splits side by side: the share that a model calibrated on one town learns, against the share on a
town it never trained on (the demo's false stops on slow cars, docs/experiments/).

    python benchmarks/investigations/creeping_restarts.py --split data/town-train:train:8 --split demo:mini_val:1

A focal car counts when it drives 0.5-4 m/s now; the car in front is the nearest vehicle observed now
whose centre lies ahead within 25 m and within 1.5 m of the focal car's heading line (agent frame: a
straight approach, which is where queues stand). "Accelerating" is an acceleration now above 0.3 m/s^2
(the car in front also faster than 1.5 m/s); stopped and moving are the recorded speed at 6 s below 1 m/s and
above 5 m/s.
"""

from __future__ import annotations

import argparse

import numpy as np

from xhgp.constants import MOVING_MPS, STOPPED_MPS
from xhgp.data.provider import SceneProvider
from xhgp.metrics.false_stops import speed_at_end

CREEPING_MPS = (0.5, 4.0)
AHEAD_M, BESIDE_M = 25.0, 1.5
ACCELERATING_MPS2, FRONT_MOVING_MPS = 0.3, 1.5


def car_in_front(scene) -> tuple[float, float] | None:
    """(speed m/s, acceleration m/s^2) now of the car in front of the focal car, or None."""
    best = None
    for agent in scene.agents:
        if agent.node_type != "vehicle" or not agent.history_mask[-1]:
            continue
        x, y, speed, acceleration = agent.history[-1, :4]
        if abs(x) < BESIDE_M and 0.0 < y < AHEAD_M and (best is None or y < best[0]):
            best = (y, float(speed), float(acceleration))
    return None if best is None else best[1:]


def rows_of(dataroot: str | None, split: str, every: int) -> np.ndarray:
    """[n, 4]: focal acceleration now, front speed, front acceleration (NaN without one), speed at 6 s."""
    dataset = SceneProvider().dataset(dataroot, None)
    rows = []
    for token in dataset.splits[split][::every]:
        scene = dataset.scene(token)
        now = float(scene.focal.history[-1, 2])
        if scene.focal.node_type != "vehicle" or not CREEPING_MPS[0] <= now < CREEPING_MPS[1]:
            continue
        front = car_in_front(scene) or (np.nan, np.nan)
        at_6 = speed_at_end(np.asarray(scene.focal.future, float))
        rows.append((float(scene.focal.history[-1, 3]), *front, at_6))
    return np.array(rows, float).reshape(-1, 4)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--split",
        action="append",
        required=True,
        metavar="DATAROOT:SPLIT:EVERY",
        help="'demo' for the demo town",
    )
    args = parser.parse_args()
    for spec in args.split:
        dataroot, split, every = spec.split(":")
        a = rows_of(None if dataroot == "demo" else dataroot, split, int(every))
        has = ~np.isnan(a[:, 1])
        front_accelerating = has & (a[:, 2] > ACCELERATING_MPS2) & (a[:, 1] > FRONT_MOVING_MPS)
        groups = {
            "no car in front": ~has,
            "car in front accelerating": front_accelerating,
            "car in front braking": has & (a[:, 2] < -ACCELERATING_MPS2),
            "both accelerating": front_accelerating & (a[:, 0] > ACCELERATING_MPS2),
            "all": np.ones(len(a), bool),
        }
        print(f"{spec}: {len(a)} cars creeping at {CREEPING_MPS[0]}-{CREEPING_MPS[1]} m/s")
        for label, sel in groups.items():
            if sel.any():
                at_6 = a[sel, 3]
                print(
                    f"  {label:26s} {sel.sum():4d}: stopped at 6 s {np.mean(at_6 < STOPPED_MPS):.2f}, "
                    f"moving {np.mean(at_6 > MOVING_MPS):.2f}"
                )


if __name__ == "__main__":
    main()
