"""The stop head: each path's stopping samples carry the probability the head predicts, the trajectories and
modes stay the model's own, the head learns the known outcome, and a prediction still ignores its batch."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest
import torch

from tests.model.batch_checks import assert_alone_as_in_a_batch
from tests.scene_builders import agent, focal, scene, straight_road
from tests.training.test_training import QUICK
from xhgp.errors import UserError
from xhgp.inference import predict_samples
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint, save_checkpoint
from xhgp.model.stop_calibration import speed_at_horizon, stop_loss, stop_weights
from xhgp.model.xhgp import XHGP
from xhgp.training.train import train

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


def driving(speed: float) -> torch.Tensor:
    """[12, 2] along +y at `speed` m/s."""
    return torch.stack([torch.zeros(12), torch.arange(1, 13) * 0.5 * speed], -1)


def stopping() -> torch.Tensor:
    """[12, 2] braking from 10 m/s to a standstill by 4 s."""
    return torch.stack([torch.zeros(12), driving(10.0)[:, 1].clamp(max=20.0)], -1)


def test_speed_at_the_horizon_is_the_last_steps_distance_over_half_a_second():
    assert speed_at_horizon(driving(8.0)).item() == pytest.approx(8.0)
    assert speed_at_horizon(stopping()).item() == 0.0


def test_each_paths_stopping_samples_carry_the_heads_probability_of_its_mass():
    # path 0: 1 stopping sample of 4; path 1: 2 of 2 stop (nothing to re-weight); path 2: none stops
    traj = torch.stack([stopping(), driving(9), driving(9), driving(9), stopping(), stopping(), driving(7)])
    path = torch.tensor([0, 0, 0, 0, 1, 1, 2])
    logits = torch.logit(torch.tensor([0.05, 0.3, 0.9]))
    w = stop_weights(traj[None], path, logits, 3)[0]
    torch.testing.assert_close(w[0], torch.tensor(0.05 * 4))  # the stopping one: q x 4 samples
    torch.testing.assert_close(w[1:4], torch.full((3,), 0.95 * 4 / 3))
    torch.testing.assert_close(w[4:], torch.ones(3))  # all stop, or none: left as they are
    for p in range(3):
        torch.testing.assert_close(w[path == p].sum(), (path == p).sum().float())  # a path keeps its mass


def test_the_weights_carry_the_logits_gradient_only_when_asked():
    traj = torch.stack([stopping(), driving(9)])[None]  # one path, one sample stopping of two
    path = torch.tensor([0, 0])
    logits = torch.zeros(1, requires_grad=True)
    assert not stop_weights(traj, path, logits, 1).requires_grad  # the modes' probabilities at inference
    w = stop_weights(traj, path, logits, 1, through_logits=True)
    w[0, 0].backward()  # more weight on stopping: a higher logit
    assert logits.grad.item() == pytest.approx(2 * 0.25)  # d(2 q)/dx at q = 0.5


def test_the_loss_reads_the_outcome_on_the_path_nearest_the_known_future():
    traj = torch.stack([stopping(), driving(10.0)])[None]  # [1, 2, 12, 2], sample i on path i
    path = torch.tensor([0, 1])
    logits = torch.zeros(2, requires_grad=True)
    loss = stop_loss(traj, path, logits, driving(10.0)[None])  # the recorded car drives on: path 1, label 0
    loss.backward()
    assert logits.grad[0] == 0 and logits.grad[1] > 0  # only path 1's logit, pushed down
    assert loss.item() == pytest.approx(np.log(2.0))


@pytest.fixture(scope="module")
def calibrated(demo_cache):
    """xhgp-town's weights with a stop head (untrained, seeded) beside xhgp-town itself, 200 samples."""
    paper, _ = load_checkpoint(resolve_checkpoint("xhgp-town"))
    torch.manual_seed(5)
    model = XHGP(dataclasses.replace(paper.config, stop_calibration=True, samples_eval=200))
    missing, unexpected = model.load_state_dict(paper.state_dict(), strict=False)
    assert not unexpected and all(k.startswith("stop_head.") for k in missing)
    with torch.no_grad():  # a head sure that no path stops
        model.stop_head.net[2].bias.fill_(-8.0)
    plain = XHGP(dataclasses.replace(paper.config, samples_eval=200))
    plain.load_state_dict(paper.state_dict())
    return plain.eval(), model.eval()


def stopped_car_ahead(distance: float):
    return scene(straight_road().lanes, [agent("stopped", 0.0, distance)], focal_agent=focal(speed=13.0))


def test_the_modes_are_the_models_own_and_their_probabilities_follow_the_head(calibrated):
    sc = stopped_car_ahead(25.0)
    a, b = (predict_samples(m, [sc], seed=2)[0] for m in calibrated)
    np.testing.assert_array_equal(a.modes, b.modes)
    assert b.probabilities.sum() == pytest.approx(1.0, abs=1e-6)
    stops = speed_at_horizon(torch.from_numpy(a.modes)).numpy() < 1.0
    assert stops.any() and not stops.all()  # something to re-weight
    assert b.probabilities[stops].sum() < a.probabilities[stops].sum() / 2
    assert {leader.agent for leader in b.mode_leaders if leader is not None} == {"stopped"}


def test_a_calibrated_prediction_does_not_depend_on_its_batch(calibrated):
    _, model = calibrated
    assert_alone_as_in_a_batch(model, [stopped_car_ahead(d) for d in (15.0, 25.0, 40.0)])


def test_a_fine_tune_adds_the_head_to_a_checkpoint_and_trains_only_it(demo_cache, tmp_path):
    torch.manual_seed(0)
    start = XHGP(QUICK.model)
    save_checkpoint(tmp_path / "start.pt", start, epoch=0)
    run = replace(
        QUICK,
        epochs=1,
        model=replace(QUICK.model, stop_calibration=True),
        init_checkpoint=str(tmp_path / "start.pt"),
        train_only=("stop_head",),
        stop_weight=1.0,
    )
    train(run, tmp_path / "run", progress=False)
    after, record = load_checkpoint(tmp_path / "run" / "last.pt")
    kept = {k: v for k, v in after.state_dict().items() if not k.startswith("stop_head.")}
    assert kept.keys() == start.state_dict().keys()
    assert all(torch.equal(v, start.state_dict()[k]) for k, v in kept.items())
    assert record["rows"][0]["train_stop"] > 0


def test_a_stop_weight_without_the_head_is_refused(demo_cache, tmp_path):
    with pytest.raises(UserError, match=r"stop_weight needs model\.stop_calibration: true"):
        train(replace(QUICK, stop_weight=1.0), tmp_path, progress=False)


def test_the_head_needs_fraction_probabilities():
    with pytest.raises(ValueError, match="stop_calibration needs probabilities: fraction"):
        dataclasses.replace(QUICK.model, stop_calibration=True, probabilities="rank")
