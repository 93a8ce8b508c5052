"""The paired counterfactual loss compares predicted and simulated changes of expected speed."""

from __future__ import annotations

import pytest
import torch

from xhgp.model.paired_loss import paired_change_loss, trajectory_speeds


def drive(speeds: list[float]) -> torch.Tensor:
    """[12, 2] along +y at the given speed per 0.5 s step."""
    v = torch.tensor(speeds)
    return torch.stack([torch.zeros(12), torch.cumsum(v * 0.5, 0)], -1)


def test_speeds_are_per_step_from_the_origin():
    assert trajectory_speeds(drive([4.0] * 12)).tolist() == pytest.approx([4.0] * 12)


def test_a_prediction_that_changes_as_the_simulation_does_costs_nothing():
    factual, slowed = drive([10.0] * 12), drive([10.0] * 6 + [4.0] * 6)
    futures = torch.stack([factual, slowed])
    trajectories = futures[:, None].expand(-1, 3, -1, -1)  # three sampled trajectories a graph
    assert paired_change_loss(trajectories, futures, pairs=1).item() == pytest.approx(0.0, abs=1e-6)


def test_a_prediction_that_ignores_the_edit_pays_the_huber_loss_of_the_missed_change():
    factual, slowed = drive([10.0] * 12), drive([10.0] * 6 + [7.0] * 6)
    futures = torch.stack([factual, slowed])
    unchanged = torch.stack([factual, factual])[:, None]
    loss = paired_change_loss(unchanged, futures, pairs=1)
    # at 2 s no change; at 4 s and 6 s a missed change of 3 m/s: Huber(3) = 3 - 0.5 with delta 1
    assert loss.item() == pytest.approx((0.0 + 2.5 + 2.5) / 3, abs=1e-5)
    with pytest.raises(ValueError, match="pairs"):
        paired_change_loss(unchanged, futures, pairs=2)


def test_sample_weights_set_the_expected_speed_as_the_modes_probabilities_do():
    factual, slowed = drive([10.0] * 12), drive([10.0] * 6 + [4.0] * 6)
    futures = torch.stack([factual, slowed])
    # the counterfactual samples one slowed and one unchanged trajectory; the factual both unchanged
    trajectories = torch.stack([torch.stack([factual, factual]), torch.stack([slowed, factual])])
    even = paired_change_loss(trajectories, futures, pairs=1)
    torch.testing.assert_close(even, paired_change_loss(trajectories, futures, 1, weights=torch.ones(2, 2)))
    # all of the counterfactual's weight on its slowed sample: its change is the simulated one
    weights = torch.tensor([[1.0, 1.0], [2.0, 0.0]])
    matched = paired_change_loss(trajectories, futures, 1, weights=weights)
    assert matched.item() == pytest.approx(0.0, abs=1e-6)
    assert even.item() > 0.5  # half the change missed at 4 s and 6 s: 3 m/s each


def test_a_smaller_threshold_pulls_a_small_missed_change_as_hard_as_a_large_one():
    factual = drive([10.0] * 12)
    futures = torch.stack([factual, factual])  # the edit changed nothing for traffic
    for delta, pull in ((1.0, 0.1), (0.05, 1.0)):  # the gradient of a 0.1 m/s miss
        slowed = drive([10.0] * 6 + [9.9] * 6).requires_grad_()
        loss = paired_change_loss(torch.stack([factual, slowed])[:, None], futures, pairs=1, delta=delta)
        (grad,) = torch.autograd.grad(loss, slowed)
        # the miss at 4 s and 6 s: d loss / d change = pull / 3 steps, change = -(last step's y) / 0.5 s
        assert grad[11, 1].item() == pytest.approx(-pull / 3 / 0.5, rel=1e-3)
