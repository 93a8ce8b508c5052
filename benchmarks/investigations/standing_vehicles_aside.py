"""How much `silence_standing_vehicles_aside` silences on a split: of the vehicles standing now (under
`STANDING_MPS`, the focal car not counted), how many stand on no lane node the focal car can drive onto
without changing lanes (aside: their vehicle-to-vehicle messages silenced), and of those standing ahead
within 2 m of the focal car's recorded future, how many the rule calls aside (a car the focal car drove up to
should not be).

    python benchmarks/investigations/standing_vehicles_aside.py --dataroot data/town-train --split val --every 8
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from xhgp.data.provider import SceneProvider
from xhgp.graph import build_heterograph
from xhgp.graph_schema import FOCAL_INDEX, LANE, LANE_SHAPE, SUCC, V2L, VEHICLE
from xhgp.model.config import ModelConfig
from xhgp.model.sampler import start_nodes
from xhgp.model.vehicle_messages import (
    STANDING_MPS,
    last_frames,
    on_own_lanes,
    reachable_lanes,
    vehicles_aside,
)

ON_FUTURE_M = 2.0


def aside_of(graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(aside [V] bool, standing [V] bool, last positions [V, 2] m agent frame) of one heterograph."""
    frame, observed = last_frames(graph[VEHICLE].x, graph[VEHICLE].mask)
    poses = graph[LANE].x.view(-1, *LANE_SHAPE)[..., :2]
    focal = torch.tensor([FOCAL_INDEX])
    own = on_own_lanes(graph[V2L].edge_index, frame[:, :2], poses, graph[LANE].mask, focal)
    lane_graph = torch.zeros(graph[LANE].num_nodes, dtype=torch.long)
    hops = ModelConfig().max_steps - 1
    reach = reachable_lanes(start_nodes(graph[LANE].init, lane_graph, 1), graph[SUCC].edge_index, hops)
    aside = vehicles_aside(graph[V2L].edge_index, own, reach, frame[:, 2], observed, focal)
    standing = observed & (frame[:, 2] < STANDING_MPS)
    standing[FOCAL_INDEX] = False
    return aside.numpy(), standing.numpy(), frame[:, :2].numpy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dataroot", default=None, help="default: the shipped demo town")
    parser.add_argument("--split", default="mini_val")
    parser.add_argument("--every", type=int, default=1, help="every n-th sample of the split")
    args = parser.parse_args()
    dataset = SceneProvider().dataset(args.dataroot, None)
    standing = aside = on_future = on_future_aside = samples = 0
    for token in dataset.splits[args.split][:: args.every]:
        scene = dataset.scene(token)
        is_aside, is_standing, position = aside_of(build_heterograph(scene))
        future = np.asarray(scene.focal.future, float)
        near = np.linalg.norm(position[:, None] - future[None], axis=-1).min(1) <= ON_FUTURE_M
        ahead_on_future = is_standing & near & (position[:, 1] > 0)
        samples += 1
        standing += int(is_standing.sum())
        aside += int((is_aside & is_standing).sum())
        on_future += int(ahead_on_future.sum())
        on_future_aside += int((is_aside & ahead_on_future).sum())
    print(f"{args.dataroot or 'demo'} {args.split}, {samples} samples:")
    print(f"  vehicles standing now: {standing}, aside {aside} ({aside / max(standing, 1):.0%})")
    print(
        f"  standing ahead within {ON_FUTURE_M:g} m of the recorded future: {on_future}, aside {on_future_aside}"
    )


if __name__ == "__main__":
    main()
