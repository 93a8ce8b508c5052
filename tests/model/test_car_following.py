"""The car-following decoder: IDM rollouts, and the XHGP forward that drives each path by them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.model.batch_checks import assert_alone_as_in_a_batch
from tests.scene_builders import agent, focal, scene, straight_road
from xhgp.inference import predict_samples
from xhgp.model.car_following import IDM_RANGES, idm_rollout
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


def typical(rows: int, **overrides: float) -> dict[str, torch.Tensor]:
    values = {name: initial for name, (_, _, initial) in IDM_RANGES.items()} | overrides
    return {name: torch.full((rows,), float(v)) for name, v in values.items()}


def test_a_car_approaching_a_stopped_leader_stops_behind_it():
    gaps = torch.tensor([10.0, 25.0, 40.0, 60.0])
    travelled, speed = idm_rollout(torch.full((4,), 13.0), gaps, torch.zeros(4), typical(4))
    assert (travelled[:, -1] < gaps).all()  # never reaches the leader's bumper
    assert (travelled.diff(dim=1) >= 0).all()  # never backwards
    assert speed[:3, -1].max() < 1.0  # the three nearer ones have stopped within 6 s
    assert speed[0, -1] <= speed[1, -1] <= speed[3, -1]


def test_without_a_leader_the_speed_goes_to_the_desired_speed_and_a_moving_leader_is_followed():
    free, speed = idm_rollout(
        torch.tensor([5.0]), torch.tensor([float("inf")]), torch.zeros(1), typical(1, desired_speed=10.0)
    )
    assert speed[0, -1] == pytest.approx(10.0, abs=1.0)
    assert free[0, -1] > 5.0 * 6.0
    followed, _ = idm_rollout(
        torch.tensor([10.0]), torch.tensor([20.0]), torch.tensor([10.0]), typical(1, desired_speed=20.0)
    )
    assert followed[0, -1] < 20.0 + 10.0 * 6.0  # the gap stays open
    assert followed[0, -1] > 10.0 * 6.0 * 0.8  # and the follower keeps moving


def test_with_two_leaders_the_follower_brakes_for_the_one_that_binds():
    """A bicycle 8 m ahead at 5 m/s and a car stopped 25 m ahead: the bicycle alone lets the follower cover
    more than 25 m in 6 s; with both it stops behind the car, and each one alone is the one-leader rollout."""
    gaps, speeds = torch.tensor([[8.0, 25.0]]), torch.tensor([[5.0, 0.0]])
    bicycle, _ = idm_rollout(torch.tensor([10.0]), gaps[:, 0], speeds[:, 0], typical(1))
    both, speed = idm_rollout(torch.tensor([10.0]), gaps, speeds, typical(1))
    assert bicycle[0, -1] > 25.0
    assert both[0, -1] < 25.0 and speed[0, -1] < 1.0
    alone, _ = idm_rollout(torch.tensor([10.0]), gaps[:, :1], speeds[:, :1], typical(1))
    assert torch.equal(alone, bicycle)
    no_second, _ = idm_rollout(
        torch.tensor([10.0]), torch.tensor([[8.0, float("inf")]]), torch.tensor([[5.0, 0.0]]), typical(1)
    )
    assert torch.equal(no_second, bicycle)  # a leader slot with nobody in it changes nothing


def test_the_rollout_is_differentiable_in_its_parameters():
    params = {k: v.requires_grad_() for k, v in typical(1).items()}
    travelled, _ = idm_rollout(torch.tensor([8.0]), torch.tensor([30.0]), torch.zeros(1), params)
    travelled[0, -1].backward()
    assert params["desired_speed"].grad.abs().item() > 0
    assert params["time_headway"].grad.abs().item() > 0


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return XHGP(ModelConfig(decoder="car_following", samples_train=20, samples_eval=60)).eval()


def test_the_binding_follower_brakes_for_a_stopped_car_behind_a_faster_bicycle():
    """follow: binding on the same weights: the car stopped 30 m ahead behind a bicycle at 5 m/s slows every
    mode more than following the bicycle alone does; with nobody behind the bicycle the two agree."""
    torch.manual_seed(0)
    first = XHGP(ModelConfig(decoder="car_following", samples_train=20, samples_eval=60)).eval()
    binding = XHGP(ModelConfig(decoder="car_following", samples_train=20, samples_eval=60, follow="binding"))
    binding.load_state_dict(first.state_dict())
    binding.eval()
    lanes = straight_road().lanes
    bicycle = agent("bicycle", 0.0, 12.0, speed=5.0, category="vehicle.bicycle")
    queue = scene(lanes, [bicycle, agent("stopped", 0.0, 30.0)], focal_agent=focal(speed=10.0))
    alone = scene(lanes, [bicycle], focal_agent=focal(speed=10.0))
    far = {}
    for name, m in (("first", first), ("binding", binding)):
        for label, sc in (("queue", queue), ("alone", alone)):
            (p,) = predict_samples(m, [sc], seed=0)
            far[name, label] = np.linalg.norm(p.modes[:, -1], axis=-1)
    assert (far["binding", "queue"] < far["first", "queue"] - 1.0).all()
    assert np.allclose(far["binding", "alone"], far["first", "alone"])


def stopped_car_ahead(distance: float):
    return scene(straight_road().lanes, [agent("stopped", 0.0, distance)], focal_agent=focal(speed=12.0))


def test_no_sampled_trajectory_drives_through_a_stopped_car_in_the_way(model):
    sc = stopped_car_ahead(25.0)
    out = predict_samples(model, [sc], seed=0)[0]
    assert out.modes[..., 1].max() < 25.0 - 4.5 + model.config.residual_along_m
    free = predict_samples(model, [scene(straight_road().lanes, [], focal_agent=focal(speed=12.0))], seed=0)[
        0
    ]
    assert (
        free.modes[:, -1, 1].max() > out.modes[:, -1, 1].max() + 5.0
    )  # the same weights drive on without it


def test_a_car_following_prediction_does_not_depend_on_its_batch(model):
    assert_alone_as_in_a_batch(model, [stopped_car_ahead(d) for d in (15.0, 25.0, 40.0)])


def test_the_training_forward_gives_gradients_to_the_decoder(model):
    from xhgp.graph import build_heterograph
    from xhgp.model.streams import SampleStreams

    model.train()
    try:
        graph = build_heterograph(stopped_car_ahead(30.0))
        out = model(graph, SampleStreams.spawn(torch.Generator().manual_seed(0), 1))
        out.modes.sum().backward()
        grads = [p.grad for p in model.decoder.parameters()]
        assert all(g is not None and torch.isfinite(g).all() for g in grads)
        assert out.leaders is not None and (out.leaders.agent == 1).any()
    finally:
        model.zero_grad()
        model.eval()


def test_each_mode_names_the_agent_in_its_way_by_its_stable_id(model):
    out = predict_samples(model, [stopped_car_ahead(25.0)], seed=0)[0]
    assert len(out.mode_leaders) == len(out.modes)
    named = [m for m in out.mode_leaders if m is not None]
    assert named and all(m.agent == "stopped" for m in named)
    assert all(0.5 <= m.share <= 1.0 and m.gap_m == pytest.approx(25.0 - 4.5, abs=1e-3) for m in named)
    free = predict_samples(model, [scene(straight_road().lanes, [], focal_agent=focal(speed=12.0))], seed=0)[
        0
    ]
    assert free.mode_leaders == (None,) * len(free.modes)


def test_a_leader_that_drives_off_lets_the_follower_go_farther_and_none_changes_nothing():
    gap, still = torch.tensor([[10.0]]), torch.tensor([[0.0]])
    stays, _ = idm_rollout(torch.tensor([8.0]), gap, still, typical(1))
    zero, _ = idm_rollout(torch.tensor([8.0]), gap, still, typical(1), leader_acceleration=torch.zeros(1, 1))
    off, _ = idm_rollout(
        torch.tensor([8.0]), gap, still, typical(1), leader_acceleration=torch.full((1, 1), 2.0)
    )
    assert torch.allclose(zero, stays)
    assert off[0, -1] > stays[0, -1] + 10.0  # the head of a queue that drives off
    assert stays[0, -1] < 10.0  # one that stays put is never passed


@pytest.fixture(scope="module")
def predicted_leader_model():
    torch.manual_seed(0)
    config = ModelConfig(
        decoder="car_following",
        samples_train=20,
        samples_eval=60,
        follow="binding",
        leader_motion="predicted",
    )
    return XHGP(config).eval()


def test_a_predicted_leader_model_trains_its_leader_head_and_keeps_batch_independence(predicted_leader_model):
    leader_head_trains_and_the_batch_does_not_matter(predicted_leader_model, stopped_car_ahead)


def leader_head_trains_and_the_batch_does_not_matter(model: XHGP, stopped_car_ahead) -> None:
    """A model with a leader-motion head: each Scene (`stopped_car_ahead(distance)`) predicted alone as in a
    batch, and a training forward gives every parameter of the head a gradient."""
    from xhgp.graph import build_heterograph
    from xhgp.model.streams import SampleStreams

    assert_alone_as_in_a_batch(model, [stopped_car_ahead(d) for d in (15.0, 25.0, 40.0)])
    model.train()
    try:
        out = model(
            build_heterograph(stopped_car_ahead(20.0)),
            SampleStreams.spawn(torch.Generator().manual_seed(0), 1),
        )
        out.modes.sum().backward()
        grads = [p.grad for p in model.decoder.leader_motion.parameters()]
        assert all(g is not None and g.abs().sum() > 0 for g in grads)
    finally:
        model.zero_grad()
        model.eval()


def test_leader_motion_predicted_is_refused_without_an_idm_decoder():
    with pytest.raises(ValueError, match="leader_motion: predicted needs decoder: car_following or yielding"):
        ModelConfig(decoder="latent", leader_motion="predicted")


def test_each_mode_names_the_agent_it_brakes_for_beyond_the_first_and_its_predicted_motion(
    predicted_leader_model,
):
    bicycle = agent("bicycle", 0.0, 12.0, speed=5.0, category="vehicle.bicycle")
    queue = scene(
        straight_road().lanes, [bicycle, agent("stopped", 0.0, 30.0)], focal_agent=focal(speed=10.0)
    )
    out = predict_samples(predicted_leader_model, [queue], seed=0)[0]
    named = [m for m in out.mode_leaders if m is not None]
    assert named and all(m.agent == "bicycle" and m.binding_agent == "stopped" for m in named)
    assert all(abs(m.acceleration_mps2) <= 3.0 for m in named)
    alone = scene(straight_road().lanes, [bicycle], focal_agent=focal(speed=10.0))
    named = [m for m in predict_samples(predicted_leader_model, [alone], seed=0)[0].mode_leaders if m]
    assert named and all(m.binding_agent is None for m in named)  # the first agent binds: named once


def test_the_residual_bounds_come_from_the_config_and_must_be_positive():
    wide = XHGP(ModelConfig(decoder="car_following", residual_along_m=6.0, residual_across_m=3.0))
    raw = torch.full((2, wide.decoder.mlp[2].out_features), 50.0)  # tanh saturates
    _, _, along, across = wide.decoder.split_outputs(raw)
    assert torch.allclose(along, torch.full_like(along, 6.0))
    assert torch.allclose(across, torch.full_like(across, 3.0))
    with pytest.raises(ValueError, match="residual_across_m must be above 0"):
        ModelConfig(decoder="car_following", residual_across_m=0.0)


def test_an_acceleration_residual_acts_on_speed_within_its_bounds():
    free = torch.tensor([float("inf")])
    start = torch.tensor([8.0])
    base, _ = idm_rollout(start, free, torch.zeros(1), typical(1, desired_speed=8.0))
    faster, faster_speed = idm_rollout(
        start,
        free,
        torch.zeros(1),
        typical(1, desired_speed=8.0),
        acceleration_residual=torch.full((1, 12), 1.0),
    )
    braking, braking_speed = idm_rollout(
        start,
        free,
        torch.zeros(1),
        typical(1, desired_speed=8.0),
        acceleration_residual=torch.full((1, 12), -3.0),
    )
    # IDM's free term pulls back above the desired speed: +1 m/s^2 settles where a (1 - (v/v0)^4) = -1
    expected = 8.0 * (1.0 + 1.0 / IDM_RANGES["max_acceleration"][2]) ** 0.25
    assert faster_speed[0, -1] == pytest.approx(expected, abs=0.1) and faster[0, -1] > base[0, -1] + 3.0
    assert braking_speed[0, -1] == 0.0 and (braking_speed >= 0).all(), "it stops, never reverses"
    assert braking[0, -1] < base[0, -1]


def test_the_acceleration_longitudinal_is_bounded_keeps_batch_independence_and_needs_its_decoder():
    config = ModelConfig(decoder="car_following", longitudinal="acceleration", residual_acceleration_mps2=1.5)
    model = XHGP(config).eval()
    raw = torch.full((2, model.decoder.mlp[2].out_features), 50.0)
    _, _, along, _ = model.decoder.split_outputs(raw)
    assert torch.allclose(along, torch.full_like(along, 1.5))
    scenes = [stopped_car_ahead(25.0), scene(straight_road().lanes, [], focal_agent=focal(speed=12.0))]
    together = predict_samples(model, scenes, seed=0)
    for sc, joint in zip(scenes, together, strict=True):
        (alone,) = predict_samples(model, [sc], seed=0)
        np.testing.assert_array_equal(alone.modes, joint.modes)
    with pytest.raises(ValueError, match="longitudinal: acceleration needs decoder: car_following"):
        ModelConfig(decoder="latent", longitudinal="acceleration")


def test_a_stopped_leader_predicted_to_brake_still_tells_its_head_that_driving_off_lets_the_follower_on():
    acceleration = torch.full((1, 1), -1.0, requires_grad=True)  # below nought: the leader stays at 0 m/s
    travelled, _ = idm_rollout(
        torch.tensor([8.0]),
        torch.tensor([[20.0]]),
        torch.tensor([[0.0]]),
        typical(1),
        leader_acceleration=acceleration,
    )
    held, _ = idm_rollout(torch.tensor([8.0]), torch.tensor([[20.0]]), torch.tensor([[0.0]]), typical(1))
    assert torch.equal(travelled.detach(), held)  # the clamp holds it at a standstill, as before
    travelled[0, -1].backward()
    assert acceleration.grad[0, 0] > 0  # more acceleration: the follower gets farther
