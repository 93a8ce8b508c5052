"""A tiny XHGP trained on hand-built scenes whose focal future is driven by one pedestrian: the walking one
(the others stand still). The focal agent swerves away from it, by an amount proportional to its offset, so
the ground-truth explanation is known: the walker's p2v edge into the focal agent."""

from __future__ import annotations

import math

import numpy as np
import torch
from torch_geometric.data import Batch

from tests import scene_builders as sb
from xhgp.data.nuscenes import DEFAULT_SETTINGS
from xhgp.data.scene import Scene
from xhgp.data.traversal import ground_truth_traversal
from xhgp.graph import build_heterograph
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP, training_loss

WALKER = "walker"
SWERVE = 1.0  # metres of swerve at 6 s per metre of the walker's offset
CONFIG = ModelConfig(
    hidden=16,
    path_attention=16,
    path_heads=2,
    latent=2,
    modes=1,
    max_steps=3,
    samples_train=4,
    samples_eval=8,
    kmeans_iterations=1,
)


def planted_scene(rng: np.random.Generator, index: int) -> Scene:
    """A straight road, the focal car at the origin heading +y at 5 m/s, a walker at x_w, three standing
    pedestrians and a parked car; the focal future swerves by -SWERVE x_w metres over 6 s."""
    road = sb.straight_road()
    x_w = float(rng.choice([-1.0, 1.0]) * rng.uniform(3, 8))  # >= 3 m: a swerve the target depends on
    walker = sb.agent(
        WALKER,
        x_w,
        float(rng.uniform(4, 16)),
        "human.pedestrian.adult",
        speed=1.5,
        heading=math.pi / 2 if x_w > 0 else -math.pi / 2,
    )
    standing = [
        sb.agent(f"ped{i}", float(rng.uniform(-9, 9)), float(rng.uniform(-5, 18)), "human.pedestrian.adult")
        for i in range(3)
    ]
    parked = [
        sb.agent(f"car{i}", float(rng.choice([-4.0, 4.0])), float(rng.uniform(0, 18))) for i in range(1)
    ]
    t = np.arange(1, 13) / 12
    future = np.stack([-SWERVE * x_w * t, 2.5 * np.arange(1, 13)], axis=1)
    focal = sb.focal(5.0, future)
    scene = sb.scene(road.lanes, [walker, *standing, *parked], focal)
    traversal = ground_truth_traversal(scene.lanes, focal.future, DEFAULT_SETTINGS.extent)
    return Scene(
        f"focal{index}", f"sample{index}", scene.map_name, focal, scene.agents, scene.lanes, traversal
    )


def planted_scenes(n: int, seed: int) -> list[Scene]:
    rng = np.random.default_rng(seed)
    return [planted_scene(rng, i) for i in range(n)]


def train_planted_model(steps: int = 1000, seed: int = 0) -> XHGP:
    """The tiny model trained on 256 planted scenes (about 20 s on 2 cores)."""
    torch.manual_seed(seed)
    graphs = [build_heterograph(s) for s in planted_scenes(256, seed)]
    model = XHGP(CONFIG)
    optimiser = torch.optim.Adam(model.parameters(), lr=5e-3)
    generator = torch.Generator().manual_seed(seed)
    order = np.random.default_rng(seed)
    model.train()
    for _ in range(steps):
        batch = Batch.from_data_list([graphs[i] for i in order.choice(len(graphs), 32, replace=False)])
        loss, _ = training_loss(model(batch, generator), batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    return model.eval()
