"""Whether nuScenes' attribute tells a standing car that will stay from one that will drive off: over the
samples of a split, every standing vehicle (box speed now below 0.5 m/s, the devkit's `box_velocity`) by the
attribute its annotation carries now (`vehicle.parked`, `vehicle.stopped`, ...), and the share of them
displaced more than 2 m 3 s and 6 s later (the instance's next annotations). The model's graph carries no
attribute today, so its leader-motion head must guess from the history, which is the same standing history
for both (docs/experiments/).

    python benchmarks/investigations/standing_vehicles_by_attribute.py --split data/town-train:train --split demo:mini_val
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from xhgp.data.provider import SceneProvider

STANDING_MPS = 0.5
DROVE_OFF_M = 2.0
STEPS_3S, STEPS_6S = 6, 12  # annotations at 2 Hz


def position_after(nusc, annotation: dict, steps: int) -> np.ndarray | None:
    """The box centre [2] m (global frame) `steps` annotations later, or None when the track ends first."""
    for _ in range(steps):
        if not annotation["next"]:
            return None
        annotation = nusc.get("sample_annotation", annotation["next"])
    return np.asarray(annotation["translation"][:2], float)


def standing_rows(dataroot: str | None, split: str) -> dict[str, list[tuple[float, float]]]:
    """{attribute: [(displacement at 3 s, at 6 s) m]} of the standing vehicles in the split's samples."""
    dataset = SceneProvider().dataset(dataroot, None)
    nusc = dataset.nusc
    samples = {token.split("_")[1] for token in dataset.splits[split]}
    rows: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for sample_token in sorted(samples):
        for ann_token in nusc.get("sample", sample_token)["anns"]:
            annotation = nusc.get("sample_annotation", ann_token)
            if (
                not annotation["category_name"].startswith("vehicle.")
                or "cycle" in annotation["category_name"]
            ):
                continue
            velocity = nusc.box_velocity(ann_token)[:2]
            if not np.all(np.isfinite(velocity)) or np.linalg.norm(velocity) >= STANDING_MPS:
                continue
            now = np.asarray(annotation["translation"][:2], float)
            later = [position_after(nusc, annotation, steps) for steps in (STEPS_3S, STEPS_6S)]
            if later[1] is None:
                continue
            names = [nusc.get("attribute", a)["name"] for a in annotation["attribute_tokens"]] or ["(none)"]
            rows[names[0]].append(tuple(float(np.linalg.norm(p - now)) for p in later))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--split", action="append", required=True, metavar="DATAROOT:SPLIT", help="'demo' for the demo town"
    )
    args = parser.parse_args()
    for spec in args.split:
        dataroot, split = spec.split(":")
        rows = standing_rows(None if dataroot == "demo" else dataroot, split)
        print(f"{spec}: standing vehicles (< {STANDING_MPS} m/s) by their attribute now")
        for name, values in sorted(rows.items()):
            moved = np.asarray(values, float)
            print(
                f"  {name:18s} {len(moved):6d}: drove off (> {DROVE_OFF_M:.0f} m) by 3 s "
                f"{np.mean(moved[:, 0] > DROVE_OFF_M):.2f}, by 6 s {np.mean(moved[:, 1] > DROVE_OFF_M):.2f}"
            )


if __name__ == "__main__":
    main()
