"""The interaction term: sampled trajectories that drive into an agent with a known future are penalised,
by how deep they go, and the gradient pushes them out; graphs without known futures add nothing."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from torch_geometric.data import Batch

from tests.scene_builders import agent, straight_road
from xhgp.graph import build_heterograph, ensure_agent_futures, with_agent_futures
from xhgp.graph_schema import VEHICLE
from xhgp.model.interaction import box_penetration, interaction_loss
from xhgp.training.augment import flip_horizontal


def test_box_penetration_is_the_smaller_depth_and_follows_the_heading():
    half = torch.tensor([1.0, 2.0])  # half width, half length
    centre = torch.zeros(2)
    points = torch.tensor([[0.0, 0.0], [0.0, 1.5], [0.8, 0.0], [0.0, 2.5], [1.5, 0.0]])
    depth = box_penetration(points, centre, torch.tensor(0.0), half)
    assert depth.tolist() == pytest.approx([1.0, 0.5, 0.2, 0.0, 0.0])
    turned = box_penetration(torch.tensor([[1.5, 0.0]]), centre, torch.tensor(math.pi / 2), half)
    assert turned.item() == pytest.approx(0.5)  # the box now lies along x


def _stopped_ahead(distance: float = 12.0):
    """The straight road with a car stopped `distance` m ahead of the focal agent, its future known."""
    base = straight_road()
    stopped = agent("stopped", 0.0, distance)
    scene = replace(base, agents=(*base.agents, stopped))
    futures = {a.instance_token: np.full((12, 2), np.nan) for a in scene.agents}
    futures["stopped"] = np.tile([0.0, distance], (12, 1))
    return with_agent_futures(build_heterograph(scene), scene, futures), scene


def _trajectories(speeds: list[float]) -> torch.Tensor:
    """[1, S, 12, 2] straight ahead along +y at each speed (m/s)."""
    t = torch.arange(1, 13) * 0.5
    return torch.stack([torch.stack([torch.zeros(12), v * t], -1) for v in speeds])[None]


def test_driving_through_a_stopped_car_costs_and_stopping_before_it_does_not():
    graph, _ = _stopped_ahead(12.0)
    through = interaction_loss(_trajectories([10.0]), graph)
    stopping = interaction_loss(_trajectories([1.0]), graph)
    assert through.item() > 0.1
    assert stopping.item() == 0.0
    half_through = interaction_loss(_trajectories([10.0, 1.0]), graph)
    assert half_through.item() == pytest.approx(through.item() / 2)  # the mean over every sample


def test_the_gradient_pushes_the_samples_out_of_the_box():
    graph, _ = _stopped_ahead(12.0)
    traj = _trajectories([10.0]).requires_grad_(True)
    interaction_loss(traj, graph).backward()
    inside = (traj.detach()[0, 0, :, 1] - 12.0).abs() < 4.0
    assert inside.any()
    assert traj.grad[0, 0, inside].abs().sum() > 0
    assert traj.grad[0, 0, ~inside].abs().sum() == 0


def test_unknown_futures_and_the_focal_agent_add_nothing():
    base = straight_road()
    factual = ensure_agent_futures(build_heterograph(base))
    assert interaction_loss(_trajectories([10.0]), factual).item() == 0.0
    graph, _ = _stopped_ahead(12.0)
    assert torch.isnan(graph[VEHICLE].future[0]).all()  # the focal row: its future is the label y


def test_a_batch_term_is_the_mean_of_its_graphs():
    graph, _ = _stopped_ahead(12.0)
    factual = ensure_agent_futures(build_heterograph(straight_road()))
    batch = Batch.from_data_list([graph, factual])
    traj = torch.cat([_trajectories([10.0]), _trajectories([10.0])])
    alone = interaction_loss(_trajectories([10.0]), graph).item()
    assert interaction_loss(traj, batch).item() == pytest.approx(alone / 2)


def test_a_flip_mirrors_the_known_futures_and_their_headings():
    base = straight_road()
    mover = agent("mover", 3.0, 5.0, speed=2.0, heading=0.3)
    scene = replace(base, agents=(*base.agents, mover))
    d = np.array([-math.sin(0.3), math.cos(0.3)])
    futures = {"mover": np.array([3.0, 5.0]) + np.arange(1, 13)[:, None] * 1.0 * d}
    graph = with_agent_futures(build_heterograph(scene), scene, futures)
    row = [a.instance_token for a in scene.vehicles()].index("mover") + 1
    assert graph[VEHICLE].future_heading[row].numpy() == pytest.approx(np.full(12, 0.3), abs=1e-5)
    flipped = flip_horizontal(Batch.from_data_list([graph]), 1.0, torch.Generator().manual_seed(0))
    assert flipped[VEHICLE].future[row, :, 0].numpy() == pytest.approx(
        -graph[VEHICLE].future[row, :, 0].numpy()
    )
    assert flipped[VEHICLE].future_heading[row].numpy() == pytest.approx(np.full(12, -0.3), abs=1e-5)


def test_future_headings_follow_the_motion_and_keep_the_last_one_when_stopped_or_unknown():
    """A mover turning left, stopping, then unannotated for two steps and moving on: each heading is that
    of the step from the last known point; a stopped step or an unknown point keeps the heading before it,
    and an agent that never moves keeps its own."""
    base = straight_road()
    turner = agent("turner", 0.0, 10.0, speed=2.0, heading=0.0)
    parked = agent("parked", 4.0, 20.0, speed=0.0, heading=1.0)
    scene = replace(base, agents=(*base.agents, turner, parked))
    path = np.array(
        [
            [0.0, 11.0],
            [0.0, 12.0],
            [-1.0, 12.0],
            [-1.0, 12.0],
            [np.nan, np.nan],
            [np.nan, np.nan],
            [-1.0, 13.0],
            [-1.0, 13.01],
            [-2.0, 13.01],
            [-2.0, 13.01],
            [-2.0, 13.01],
            [-2.0, 13.01],
        ]
    )
    futures = {"turner": path, "parked": np.tile([4.0, 20.0], (12, 1))}
    graph = with_agent_futures(build_heterograph(scene), scene, futures)
    rows = [a.instance_token for a in scene.vehicles()]
    turning = graph[VEHICLE].future_heading[rows.index("turner") + 1].numpy()
    left = math.pi / 2  # a step along -x, 0 along +y, positive left
    expected = [0.0, 0.0, left, left, left, left, 0.0, 0.0, left, left, left, left]
    assert turning == pytest.approx(expected, abs=1e-6)
    assert graph[VEHICLE].future_heading[rows.index("parked") + 1].numpy() == pytest.approx(np.full(12, 1.0))
    assert graph[VEHICLE].future_heading[0].numpy() == pytest.approx(
        np.zeros(12)
    )  # the focal: its future is y
