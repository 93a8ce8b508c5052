"""The leader-motion term: each path's predicted leader acceleration held to the one its known future shows."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
import torch
from torch_geometric.data import HeteroData

from tests.training.test_training import QUICK
from xhgp.errors import UserError
from xhgp.graph_schema import PEDESTRIAN, VEHICLE
from xhgp.model.config import ModelConfig
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.leader_motion_loss import leader_motion_loss, realised_acceleration
from xhgp.training.train import train

T = torch.arange(1, 13, dtype=torch.float64) * 0.5  # the future's times, s


def along_y(distance: torch.Tensor) -> torch.Tensor:
    """[R, 12, 2] points at these distances [R, 12] along +y."""
    return torch.stack([torch.zeros_like(distance), distance], -1)


def test_the_realised_acceleration_of_constant_speed_standing_and_accelerating_leaders():
    speeds = torch.tensor([8.0, 0.0, 0.0, 2.0], dtype=torch.float64)
    accelerations = torch.tensor([0.0, 0.0, 2.0, 10.0], dtype=torch.float64)
    future = along_y(speeds[:, None] * T + 0.5 * accelerations[:, None] * T**2)
    got = realised_acceleration(future, speeds)
    torch.testing.assert_close(
        got, torch.tensor([0.0, 0.0, 2.0, 3.0], dtype=torch.float64)
    )  # held within +-3


def graph_with_futures(futures: list[torch.Tensor | None], pedestrian: torch.Tensor | None) -> HeteroData:
    """A batch of one graph: a focal vehicle (index 0), vehicles with these futures (None: unknown) and one
    pedestrian with `pedestrian` as its future."""
    batch = HeteroData()
    nan = torch.full((12, 2), float("nan"))
    rows = [nan] + [nan if f is None else f.float() for f in futures]
    batch[VEHICLE].future = torch.stack(rows)
    batch[PEDESTRIAN].future = (nan if pedestrian is None else pedestrian.float()).unsqueeze(0)
    batch.y = torch.zeros(1, 12, 2)
    return batch


def leaders(
    agent: list[int], speed: list[float], acceleration: list[float], pedestrian: list[bool]
) -> PathLeaders:
    n = len(agent)
    return PathLeaders(
        gap=torch.full((n,), 10.0),
        speed=torch.tensor(speed),
        agent=torch.tensor(agent),
        is_pedestrian=torch.tensor(pedestrian),
        acceleration=torch.tensor(acceleration, requires_grad=True),
    )


def test_the_loss_holds_each_vehicle_leader_to_its_future_and_leaves_out_the_rest():
    drives_off = along_y((0.5 * 2.0 * T**2)[None])[0]
    stays = along_y(torch.zeros(1, 12))[0]
    walks = along_y((1.4 * T)[None])[0]
    batch = graph_with_futures([drives_off, stays, None], walks)
    # paths led by: the queue's head (predicted 2.0: right), the stopped car (predicted 1.0: 1 m/s^2 off), a
    # vehicle whose future is unknown, the pedestrian (index 4: vehicles first), and nobody (-1)
    led = leaders(
        [1, 2, 3, 4, -1], [0.0, 0.0, 0.0, 0.0, 0.0], [2.0, 1.0, -3.0, -3.0, 3.0], [False] * 3 + [True, False]
    )
    loss = leader_motion_loss(led, batch)
    torch.testing.assert_close(loss, torch.tensor(0.5 * 1.0**2 / 2))  # Huber of 1 m/s^2, over the 2 known
    loss.backward()
    assert led.acceleration.grad[1] > 0 and led.acceleration.grad[[0, 2, 3, 4]].abs().sum() == 0


def test_no_predicted_motion_or_no_futures_adds_nothing():
    stays = along_y(torch.zeros(1, 12))[0]
    batch = graph_with_futures([stays], None)
    held = replace(leaders([1], [0.0], [1.0], [False]), acceleration=None)
    assert leader_motion_loss(held, batch) == 0
    assert leader_motion_loss(None, batch) == 0
    del batch[VEHICLE].future
    assert leader_motion_loss(leaders([1], [0.0], [1.0], [False]), batch) == 0


def test_the_term_is_trained_on_and_logged_and_refused_without_a_leader_head(demo_cache, tmp_path):
    model = replace(QUICK.model, decoder="yielding", follow="binding", leader_motion="predicted")
    train(replace(QUICK, epochs=1, leader_motion_weight=1.0, model=model), tmp_path, progress=False)
    row = json.loads((tmp_path / "log.json").read_text())[0]
    assert row["train_leader_motion"] > 0.0
    with pytest.raises(UserError, match=r"leader_motion_weight needs model\.leader_motion: predicted"):
        train(replace(QUICK, leader_motion_weight=1.0, model=ModelConfig(decoder="yielding")), tmp_path / "x")


def test_with_a_predicted_uncertainty_the_loss_is_the_gaussian_likelihood():
    stays = along_y(torch.zeros(1, 12))[0]
    batch = graph_with_futures([stays], None)
    led = replace(
        leaders([1], [0.0], [1.0], [False]), acceleration_std=torch.tensor([2.0], requires_grad=True)
    )
    loss = leader_motion_loss(led, batch)
    torch.testing.assert_close(loss, torch.tensor(0.5 * (1.0 / 2.0) ** 2 + math.log(2.0)))
    loss.backward()
    assert led.acceleration_std.grad[0] > 0  # 1 m/s^2 off: a narrower spread is more likely


def two_graphs_one_counterfactual() -> tuple[HeteroData, PathLeaders]:
    """Two graphs, each a focal vehicle and one leader that stays; the second graph is a counterfactual.
    The first graph's leader is predicted 1 m/s^2 off, the second's 2 m/s^2 off."""
    stays = along_y(torch.zeros(1, 12))[0].float()
    nan = torch.full((12, 2), float("nan"))
    batch = HeteroData()
    batch[VEHICLE].future = torch.stack([nan, stays, nan, stays])
    batch[VEHICLE].batch = torch.tensor([0, 0, 1, 1])
    batch[PEDESTRIAN].future = torch.zeros(0, 12, 2)
    batch[PEDESTRIAN].batch = torch.zeros(0, dtype=torch.long)
    batch.y = torch.zeros(2, 12, 2)
    batch.counterfactual = torch.tensor([False, True])
    return batch, leaders([1, 3], [0.0, 0.0], [1.0, 2.0], [False, False])


def test_counterfactual_leaders_weigh_as_configured_in_a_weighted_mean():
    batch, led = two_graphs_one_counterfactual()
    recorded, counterfactual = 0.5 * 1.0**2, 2.0 - 0.5  # the Huber loss (delta 1) of 1 and 2 m/s^2
    torch.testing.assert_close(leader_motion_loss(led, batch), torch.tensor((recorded + counterfactual) / 2))
    torch.testing.assert_close(
        leader_motion_loss(led, batch, counterfactual_weight=3.0),
        torch.tensor((recorded + 3.0 * counterfactual) / 4),
    )
    torch.testing.assert_close(
        leader_motion_loss(led, batch, counterfactual_weight=0.0), torch.tensor(recorded)
    )
    del batch.counterfactual  # no flag: every leader is a recorded one
    torch.testing.assert_close(
        leader_motion_loss(led, batch, counterfactual_weight=3.0),
        torch.tensor((recorded + counterfactual) / 2),
    )


def test_a_counterfactual_weight_without_counterfactuals_to_weigh_is_refused(tmp_path):
    model = replace(QUICK.model, decoder="yielding", follow="binding", leader_motion="predicted")
    cfg = replace(QUICK, leader_motion_weight=1.0, leader_motion_counterfactual_weight=3.0, model=model)
    with pytest.raises(
        UserError, match=r"leader_motion_counterfactual_weight .* needs .* counterfactual_data"
    ):
        train(cfg, tmp_path / "run")
    assert not (tmp_path / "run").exists()
