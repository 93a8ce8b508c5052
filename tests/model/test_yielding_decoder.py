"""The yielding decoder: the paper's decoder, each trajectory held back along itself behind the agent in the
way of its path, as far as an IDM driver gets. Nobody in the way: the paper decoder's numbers, bit for bit."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.model.batch_checks import assert_alone_as_in_a_batch
from tests.scene_builders import agent, focal, scene, straight_road
from xhgp.inference import predict_samples
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.model.in_the_way import CAR_LENGTH_M, PEDESTRIAN_CLEARANCE_M
from xhgp.model.xhgp import XHGP
from xhgp.model.yielding_decoder import LEADER_CAP_MARGIN_M, held_back

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


def straight(speed: float, rows: int = 1) -> torch.Tensor:
    """[rows, 12, 2] driving along +y at `speed` m/s."""
    y = torch.arange(1, 13, dtype=torch.float32) * 0.5 * speed
    return torch.stack([torch.zeros(12), y], -1).expand(rows, -1, -1).clone()


def test_a_trajectory_within_reach_is_left_as_it_is():
    traj = torch.randn(4, 12, 2).cumsum(1)
    assert torch.equal(held_back(traj, torch.full((4, 12), math.inf)), traj)


def test_points_beyond_reach_are_moved_back_along_the_trajectory_never_back_in_time():
    traj = straight(10.0)
    reach = torch.tensor([[3.0, 4.0, 6.0, 8.0, 9.0, 9.5, 9.8, 9.9, 10.0, 10.0, 10.0, 10.0]])
    y = held_back(traj, reach)[0, :, 1]
    torch.testing.assert_close(y, torch.minimum(traj[0, :, 1], reach[0]), atol=1e-4, rtol=0)
    assert (y.diff() >= 0).all() and y.max() <= 10.0 + 1e-4


def test_holding_back_follows_a_bend():
    angle = torch.linspace(0.1, 1.2, 12)
    traj = torch.stack([20 * (1 - torch.cos(angle)), 20 * torch.sin(angle)], -1)[None]
    out = held_back(traj, torch.full((1, 12), 10.0))[0]
    radius = (out - torch.tensor([20.0, 0.0])).norm(dim=-1)
    torch.testing.assert_close(radius, torch.full((12,), 20.0), atol=0.05, rtol=0)  # stays on the bend


def test_a_held_mode_that_resumes_goes_on_from_its_held_speed_and_keeps_the_time_it_lost():
    traj = straight(10.0)  # 5 m a step
    reach = torch.full((1, 12), math.inf)
    reach[0, :4] = 3.0  # held 3 m on for 2 s, then nothing holds it
    jumped = held_back(traj, reach)[0, :, 1]
    resumed = held_back(traj, reach, resume_acceleration=2.6)[0, :, 1]
    assert jumped[4] == traj[0, 4, 1]  # the default: back on its trajectory in one step (20 m in 0.5 s)
    torch.testing.assert_close(resumed[:4], torch.full((4,), 3.0))
    speed = torch.diff(resumed, prepend=torch.zeros(1)) / 0.5
    assert (speed[4:].diff() <= 2.6 * 0.5 + 1e-4).all() and (speed <= 10.0 + 1e-4).all()
    assert (resumed <= traj[0, :, 1] + 1e-4).all() and resumed[-1] < traj[0, -1, 1] - 10.0  # still behind


def test_a_queue_that_drives_off_holds_a_mode_behind_the_car_standing_at_its_end():
    from xhgp.model.car_following import followed
    from xhgp.model.in_the_way import PathLeaders
    from xhgp.model.yielding_decoder import LEADER_CAP_MARGIN_M, behind_leaders

    def one(gap, agent, offset=None):
        t = torch.tensor
        return PathLeaders(t([gap]), t([0.0]), t([agent]), t([False]), room_offset=offset)

    first = dataclasses.replace(one(4.5, 1), acceleration=torch.tensor([2.0]))  # a queue's head driving off
    end = one(25.5, 2, torch.tensor([7.0]))  # the first car's length and a jam gap in front of the end
    leaders = dataclasses.replace(
        first, binding=first, queue=dataclasses.replace(end, acceleration=torch.zeros(1))
    )
    gap, speed, acceleration = followed(leaders, torch.tensor([0]))
    torch.testing.assert_close(gap, torch.tensor([[4.5, 4.5, 18.5]]))
    reach = behind_leaders(gap, speed, acceleration)
    # the first drives off; the end stays
    assert reach[0, -1].item() == pytest.approx(18.5 - LEADER_CAP_MARGIN_M)
    alone = behind_leaders(gap[:, :2], speed[:, :2], acceleration[:, :2])
    assert alone[0, -1].item() > 30.0  # without the queue's end the mode follows the first car away


def test_resuming_changes_nothing_for_a_mode_never_held():
    generator = torch.Generator().manual_seed(0)
    traj = torch.randn(400, 12, 2, generator=generator).cumsum(
        1
    )  # some round an accumulated arc off by an ulp
    out = held_back(traj, torch.full((400, 12), math.inf), resume_acceleration=2.6)
    assert torch.equal(out, traj)


def test_resuming_needs_the_yielding_decoder():
    from xhgp.model.config import ModelConfig

    held = XHGP(
        ModelConfig(decoder="yielding", yielding_cap="leader_until_clear", yielding_resume="accelerate")
    )
    assert held.decoder.resume_acceleration == 2.6 and held.decoder.cap == "leader_until_clear"
    assert XHGP(ModelConfig(decoder="yielding")).decoder.resume_acceleration is None

    with pytest.raises(ValueError, match="yielding_resume: accelerate needs decoder: yielding"):
        ModelConfig(yielding_resume="accelerate")
    with pytest.raises(ValueError, match="yielding_resume must be one of jump, accelerate"):
        ModelConfig(decoder="yielding", yielding_resume="teleport")


@pytest.fixture(scope="module")
def models(demo_cache):
    paper, _ = load_checkpoint(resolve_checkpoint("xhgp-town"))
    yielding = XHGP(dataclasses.replace(paper.config, decoder="yielding", samples_eval=200))
    missing, unexpected = yielding.load_state_dict(paper.state_dict(), strict=False)
    assert not unexpected and all(k.startswith("decoder.idm.") for k in missing)
    paper = XHGP(dataclasses.replace(paper.config, samples_eval=200))
    paper.load_state_dict(yielding.state_dict(), strict=False)
    return paper.eval(), yielding.eval()


def stopped_car_ahead(distance: float):
    return scene(straight_road().lanes, [agent("stopped", 0.0, distance)], focal_agent=focal(speed=13.0))


def test_with_nobody_in_the_way_it_is_the_paper_decoder_bit_for_bit(models):
    free = scene(straight_road().lanes, [agent("behind", 0.0, -20.0)], focal_agent=focal(speed=13.0))
    a, b = (predict_samples(m, [free], seed=4)[0] for m in models)
    np.testing.assert_array_equal(a.modes, b.modes)
    np.testing.assert_array_equal(a.probabilities, b.probabilities)


def test_a_car_stopped_ahead_is_stopped_for_where_the_paper_decoder_drives_on(models):
    paper, yielding = models
    sc = stopped_car_ahead(30.0)
    drives_on = predict_samples(paper, [sc], seed=0)[0]
    yields = predict_samples(yielding, [sc], seed=0)[0]
    assert yields.modes[:, -1, 1].max() < 30.0 - 2.0  # every mode ends behind the car's back (length 4.5 m)
    assert drives_on.modes[:, -1, 1].max() > yields.modes[:, -1, 1].max() + 5.0
    assert {leader.agent for leader in yields.mode_leaders if leader is not None} == {"stopped"}


def test_a_yielding_prediction_does_not_depend_on_its_batch(models):
    _, yielding = models
    assert_alone_as_in_a_batch(yielding, [stopped_car_ahead(d) for d in (15.0, 25.0, 40.0)])


@pytest.mark.parametrize(
    ("config", "fresh"),
    [
        ("yielding-finetune.yaml", "decoder.idm."),
        ("yielding-leader-motion-balanced-finetune.yaml", "decoder.leader_motion."),
    ],
)
def test_a_fine_tune_keeps_the_paper_decoder_and_starts_only_the_new_heads_afresh(demo_cache, config, fresh):
    from xhgp.training.config import load_train_config
    from xhgp.training.train import _initial_weights, _load_start

    cfg = load_train_config(Path(__file__).resolve().parents[2] / "configs" / config)
    model = XHGP(cfg.model)
    _load_start(model, _initial_weights(cfg), cfg)
    paper, _ = load_checkpoint(resolve_checkpoint("xhgp-town"))
    for key, value in paper.state_dict().items():
        assert torch.equal(model.state_dict()[key], value), key
    assert any(k.startswith(fresh) for k in model.state_dict())


@pytest.fixture(scope="module")
def moving_leader_model(models):
    """The yielding decoder with the binding agent and predicted leader motion, on xhgp-town's weights."""
    paper, _ = models
    config = dataclasses.replace(
        paper.config, decoder="yielding", follow="binding", leader_motion="predicted"
    )
    model = XHGP(config)
    missing, unexpected = model.load_state_dict(paper.state_dict(), strict=False)
    assert not unexpected and all(k.startswith(("decoder.idm.", "decoder.leader_motion.")) for k in missing)
    return model.eval()


def leader_driving_off(model: XHGP, acceleration: float) -> None:
    """Make the leader-motion head predict `acceleration` (m/s^2) for every leader."""
    last = model.decoder.leader_motion.mlp[2]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(math.atanh(acceleration / 3.0))  # LEADER_MAX_ACCELERATION * tanh


def test_the_cap_behind_a_queue_head_predicted_to_drive_off_opens(moving_leader_model):
    model = moving_leader_model
    sc = stopped_car_ahead(20.0)
    head = {k: v.clone() for k, v in model.decoder.leader_motion.state_dict().items()}
    try:
        leader_driving_off(model, 0.0)
        stays = predict_samples(model, [sc], seed=0)[0]
        leader_driving_off(model, 2.5)
        drives_off = predict_samples(model, [sc], seed=0)[0]
    finally:
        model.decoder.leader_motion.load_state_dict(head)
    assert stays.modes[:, -1, 1].max() < 20.0 - 2.0  # behind the back of a leader that stays put
    assert drives_off.modes[:, -1, 1].max() > stays.modes[:, -1, 1].max() + 5.0
    assert {leader.agent for leader in drives_off.mode_leaders if leader is not None} == {"stopped"}


def test_a_yielding_model_with_leader_motion_trains_its_head_and_keeps_batch_independence(
    moving_leader_model,
):
    from tests.model.test_car_following import leader_head_trains_and_the_batch_does_not_matter

    leader_head_trains_and_the_batch_does_not_matter(moving_leader_model, stopped_car_ahead)


def test_behind_leaders_keeps_the_margin_to_the_nearest_back_as_each_leader_moves():
    from xhgp.model.yielding_decoder import behind_leaders

    t = torch.arange(1, 13, dtype=torch.float32) * 0.5
    gap = torch.tensor([[20.0], [20.0], [20.0], [math.inf], [0.5]])
    speed = torch.tensor([[0.0], [5.0], [0.0], [0.0], [0.0]])
    acceleration = torch.tensor([[0.0], [0.0], [2.0], [0.0], [-1.0]])
    room = behind_leaders(gap, speed, acceleration, margin_m=1.0)
    torch.testing.assert_close(room[0], torch.full((12,), 19.0))  # a stopped car: its back less 1 m
    torch.testing.assert_close(room[1], 19.0 + 5.0 * t)  # one driving on at 5 m/s
    torch.testing.assert_close(room[2], 19.0 + t**2)  # one driving off at 2 m/s^2
    assert torch.isinf(room[3]).all()  # nobody in the way
    assert torch.equal(room[4], torch.zeros(12))  # already closer than the margin: stay put
    two = behind_leaders(torch.tensor([[30.0, 20.0]]), torch.tensor([[0.0, 5.0]]), None, margin_m=1.0)
    torch.testing.assert_close(two[0], torch.minimum(torch.full((12,), 29.0), 19.0 + 5.0 * t))


@pytest.fixture(scope="module")
def leader_cap_model(models):
    paper, _ = models
    config = dataclasses.replace(
        paper.config, decoder="yielding", follow="binding", leader_motion="predicted", yielding_cap="leader"
    )
    model = XHGP(config)
    missing, unexpected = model.load_state_dict(paper.state_dict(), strict=False)
    assert not unexpected and all(k.startswith("decoder.leader_motion.") for k in missing)
    leader_driving_off(model, 0.0)  # a fresh head moves the stopped car by chance: it stays
    return model.eval()


def test_with_the_leader_cap_no_mode_passes_a_stopped_cars_back_and_free_roads_are_the_paper_decoders(
    models, leader_cap_model
):
    paper, _ = models
    sc = stopped_car_ahead(20.0)
    capped = predict_samples(leader_cap_model, [sc], seed=0)[0]
    free = predict_samples(paper, [sc], seed=0)[0]
    back = 20.0 - 4.5 / 2  # the stopped car's back (a 4.5 m car); the focal box centre stays behind it
    assert capped.modes[:, -1, 1].max() < back - 1.0
    assert free.modes[:, -1, 1].max() > back
    nobody = scene(straight_road().lanes, [agent("behind", 0.0, -20.0)], focal_agent=focal(speed=13.0))
    a, b = (predict_samples(m, [nobody], seed=4)[0] for m in (paper, leader_cap_model))
    np.testing.assert_array_equal(a.modes, b.modes)
    assert_alone_as_in_a_batch(leader_cap_model, [stopped_car_ahead(d) for d in (15.0, 25.0, 40.0)])


def test_the_leader_cap_needs_the_yielding_decoder():
    from xhgp.model.config import ModelConfig

    with pytest.raises(ValueError, match="yielding_cap: leader needs decoder: yielding"):
        ModelConfig(decoder="car_following", yielding_cap="leader")
    with pytest.raises(ValueError, match="yielding_cap must be one of idm, leader"):
        ModelConfig(decoder="yielding", yielding_cap="wall")


def test_until_clear_a_walker_holds_modes_back_only_while_it_crosses_and_a_standing_one_not_at_all(models):
    from tests.model.test_in_the_way import PEDESTRIAN_CATEGORY, WEST, crossing_road

    paper, _ = models

    def capped(cap: str):
        config = dataclasses.replace(paper.config, decoder="yielding", yielding_cap=cap)
        model = XHGP(config)
        model.load_state_dict(paper.state_dict(), strict=True)
        return model.eval()

    whole, until_clear = capped("leader"), capped("leader_until_clear")
    fast = focal(speed=13.0)
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    standing = agent("standing", 1.0, 26.0, category=PEDESTRIAN_CATEGORY)
    crossing = scene(crossing_road(), [walker], focal_agent=fast)
    held = predict_samples(whole, [crossing], seed=0)[0].modes[:, :, 1]
    released = predict_samples(until_clear, [crossing], seed=0)[0].modes[:, :, 1]
    before_crossing = 26.0 - 2.75  # the walker's clearance: half a car and half a pedestrian
    assert held.max() < before_crossing  # held back for the whole horizon
    clears = 4  # it walks out at (1 + 2.5 m) / 1.4 m/s = 2.5 s: the steps at 0.5 ... 2 s are held
    assert released[:, :clears].max() == pytest.approx(held.max(), abs=1e-3)  # the same cap until then
    assert released[:, -1].max() > before_crossing + 10.0  # after it the modes drive on
    on_the_crossing = scene(crossing_road(), [standing], focal_agent=fast)
    a, b = (predict_samples(m, [on_the_crossing], seed=0)[0] for m in (paper, until_clear))
    np.testing.assert_array_equal(a.modes, b.modes)  # a standing pedestrian holds nobody back


def until_clear_with_moving_leaders(config, **more):
    """`config` with the yielding decoder, its cap at the leader's back (walkers until they clear), the
    binding agent and predicted leader motion, and `more`."""
    return dataclasses.replace(
        config,
        decoder="yielding",
        follow="binding",
        leader_motion="predicted",
        yielding_cap="leader_until_clear",
        **more,
    )


def test_a_leader_spread_starts_as_none_then_gives_each_sample_its_own_leader_acceleration(models):
    paper, _ = models
    base = until_clear_with_moving_leaders(paper.config)
    torch.manual_seed(0)
    plain = XHGP(base)
    plain.load_state_dict(paper.state_dict(), strict=False)
    spread = XHGP(dataclasses.replace(base, leader_spread=True))
    missing, _ = spread.load_state_dict(plain.state_dict(), strict=False)
    assert missing == ["decoder.leader_spread.weight", "decoder.leader_spread.bias"]
    plain.eval(), spread.eval()
    scenes = [stopped_car_ahead(d) for d in (15.0, 25.0, 40.0)]
    a, b = (predict_samples(m, scenes, seed=3) for m in (plain, spread))
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.modes, y.modes)  # nought at the start: the same model
    with torch.no_grad():
        spread.decoder.leader_spread.weight.fill_(1.0)
    z = torch.tensor([[1.0, 0.0, 0.0, 0.0, 0.0], [-0.5, 0.0, 0.0, 0.0, 0.0], [5.0, 5.0, 5.0, 5.0, 5.0]])
    own = spread.decoder.spread(torch.full((3, 2), 0.5), z)
    torch.testing.assert_close(own, torch.tensor([[3.0, 3.0], [-1.0, -1.0], [3.0, 3.0]]))  # within +-3
    assert_alone_as_in_a_batch(spread, scenes)


def test_a_leader_spread_needs_the_yielding_decoder_with_predicted_leader_motion():
    from xhgp.model.config import ModelConfig

    with pytest.raises(
        ValueError, match="leader_spread needs decoder: yielding and leader_motion: predicted"
    ):
        ModelConfig(decoder="yielding", leader_spread=True)


def test_an_uncertain_leader_head_starts_at_one_and_scales_each_samples_own_part(models):
    from xhgp.model.config import ModelConfig

    paper, _ = models
    config = until_clear_with_moving_leaders(paper.config, leader_spread=True, leader_uncertainty=True)
    torch.manual_seed(0)
    model = XHGP(config)
    missing, _ = model.load_state_dict(paper.state_dict(), strict=False)
    assert {k.split(".")[1] for k in missing} == {"leader_motion", "leader_spread", "leader_uncertainty"}
    model.eval()
    sc = stopped_car_ahead(20.0)
    pred = predict_samples(model, [sc], seed=0)[0]
    assert {leader.agent for leader in pred.mode_leaders if leader is not None} == {"stopped"}
    encodings = torch.zeros(3, 2, config.hidden)
    from tests.model.test_in_the_way import leaders_of

    led = leaders_of(sc, [[0, 1, 2]] * 3, binding=True)
    std = model.decoder.leader_uncertainty(encodings, led, torch.full((3,), 13.0))
    torch.testing.assert_close(std, torch.ones(3, 2), atol=0.1, rtol=0)  # about 1 m/s^2 at the start
    with torch.no_grad():
        model.decoder.leader_spread.weight.fill_(1.0)
    z = torch.tensor([[0.5, 0.0, 0.0, 0.0, 0.0]])
    own = model.decoder.spread(torch.zeros(1, 2), z, torch.tensor([[0.2, 2.0]]))
    torch.testing.assert_close(own, torch.tensor([[0.1, 1.0]]))  # the latent's part times each leader's std
    with pytest.raises(ValueError, match="leader_uncertainty needs leader_spread: true"):
        ModelConfig(decoder="yielding", leader_motion="predicted", leader_uncertainty=True)


def test_each_mode_names_the_car_standing_at_the_end_of_its_queue(models):
    paper, _ = models
    queued = XHGP(dataclasses.replace(paper.config, decoder="yielding", follow="queue"))
    queued.load_state_dict(paper.state_dict(), strict=False)
    sc = scene(
        straight_road().lanes,
        [agent("crawling", 0.0, 9.0, speed=0.3), agent("stopped", 0.0, 30.0)],
        focal_agent=focal(speed=2.0),
    )
    out = predict_samples(queued.eval(), [sc], seed=0)[0]
    named = [m for m in out.mode_leaders if m is not None]
    assert named and all(m.agent == "crawling" and m.queue_agent == "stopped" for m in named)
    assert out.modes[:, :, 1].max() < 30.0 - CAR_LENGTH_M - 4.5 - 2.5 + 1e-3  # behind the queue's room


def test_a_car_ahead_waiting_for_a_walker_beyond_it_holds_the_queue_once_the_walker_head_learns_it(
    moving_leader_model,
):
    from tests.model.test_in_the_way import PEDESTRIAN_CATEGORY, WEST, crossing_road

    plain = moving_leader_model
    config = dataclasses.replace(plain.config, follow="queue", yielding_cap="leader_until_clear")
    weights = {k: v for k, v in plain.state_dict().items() if not k.startswith("decoder.idm.")}  # no IDM cap
    without = XHGP(config)
    without.load_state_dict(weights, strict=True)
    seeing = XHGP(dataclasses.replace(config, leader_sees_walkers=True))
    missing, unexpected = seeing.load_state_dict(weights, strict=False)
    assert not unexpected and all(k.startswith("decoder.walker_ahead.") for k in missing)
    without.eval(), seeing.eval()
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    queue = scene(crossing_road(), [agent("car", 0.0, 12.0, speed=3.0), walker], focal_agent=focal(speed=6.0))
    free = scene(crossing_road(), [agent("car", 0.0, 12.0, speed=3.0)], focal_agent=focal(speed=6.0))
    for sc in (queue, free):  # at nought: the head as it was, bit for bit
        a, b = (predict_samples(m, [sc], seed=2)[0] for m in (without, seeing))
        np.testing.assert_array_equal(a.modes, b.modes)
        unnamed = tuple(m and dataclasses.replace(m, walker_agent=None) for m in b.mode_leaders)
        assert a.mode_leaders == unnamed  # the same, the walker beyond named besides
    leader_driving_off(seeing, 2.0)
    leader_driving_off(without, 2.0)
    with torch.no_grad():
        seeing.decoder.walker_ahead.mlp[2].bias.fill_(-5.0)  # brake hard for a walker beyond
    braking = predict_samples(seeing, [queue], seed=2)[0]
    driving_off = predict_samples(without, [queue], seed=2)[0]
    assert {m.agent for m in braking.mode_leaders if m is not None} == {"car"}
    assert {m.walker_agent for m in braking.mode_leaders if m is not None} == {"walker"}
    assert all(m.acceleration_mps2 < -2.0 for m in braking.mode_leaders if m is not None)
    assert all(m.acceleration_mps2 > 1.9 for m in driving_off.mode_leaders if m is not None)
    assert braking.modes[:, -1, 1].max() < driving_off.modes[:, -1, 1].max() - 5.0  # the queue is held
    a, b = (predict_samples(m, [free], seed=2)[0] for m in (without, seeing))
    np.testing.assert_array_equal(a.modes, b.modes)  # no walker beyond the car: nothing changes
    assert_alone_as_in_a_batch(seeing, [queue, free, stopped_car_ahead(25.0)])


def test_seeing_walkers_needs_predicted_leader_motion():
    from xhgp.model.config import ModelConfig

    with pytest.raises(ValueError, match="leader_sees_walkers needs leader_motion: predicted"):
        ModelConfig(decoder="yielding", leader_sees_walkers=True)
    config = ModelConfig(decoder="car_following", leader_motion="predicted", leader_sees_walkers=True)
    assert XHGP(config).decoder.walker_ahead is not None
    assert XHGP(dataclasses.replace(config, leader_sees_walkers=False)).decoder.walker_ahead is None


def test_a_leader_waits_within_its_room_until_the_walker_beyond_it_has_cleared_then_goes_on():
    from xhgp.model.car_following import leader_steps
    from xhgp.model.yielding_decoder import WalkersBeyond, waited_for_walkers

    speed = torch.tensor([[0.0, 0.0, 8.0]])  # driving off from standing (twice), and driving on at 8 m/s
    acceleration = torch.tensor([[2.0, 2.0, 0.0]])
    own = leader_steps(speed, acceleration, torch.ones(1, 3, dtype=torch.bool))[1]
    walkers = WalkersBeyond(torch.tensor([[0.5, math.inf, 3.0]]), torch.tensor([[2.0, math.inf, 1.0]]))
    got = torch.stack(waited_for_walkers(own, walkers), -1)[0]  # [3 leaders, 12 steps] m
    steps = torch.stack(own, -1)[0]
    # the first: its own first step (0.25 m), then held at its 0.5 m of room until the walker clears at 2 s,
    # then its own steps from the one it could not take whole
    torch.testing.assert_close(got[0, :3], torch.tensor([0.25, 0.5, 0.5]))
    torch.testing.assert_close(torch.diff(got[0, 2:]), steps[0, 1:10])
    # no walker beyond it: its own steps summed, bit for bit
    summed, travelled = [], torch.zeros(())
    for d in steps[1]:
        travelled = travelled + d
        summed.append(travelled)
    assert torch.equal(got[1], torch.stack(summed))
    # the one driving on: held at 3 m in the first step, then on at 8 m/s again
    torch.testing.assert_close(got[2], 3.0 + 4.0 * torch.arange(12, dtype=torch.float32))


def test_a_queue_waits_behind_a_car_that_waits_for_a_walker_crossing_beyond_it(moving_leader_model):
    from tests.model.test_in_the_way import PEDESTRIAN_CATEGORY, WEST, crossing_road

    plain = moving_leader_model
    config = dataclasses.replace(plain.config, follow="queue", yielding_cap="leader_until_clear")
    weights = {k: v for k, v in plain.state_dict().items() if not k.startswith("decoder.idm.")}  # no IDM cap
    without, waiting = XHGP(config), XHGP(dataclasses.replace(config, leader_waits_for_walkers=True))
    without.load_state_dict(weights, strict=True)
    waiting.load_state_dict(weights, strict=True)  # a rule: no weights of its own
    for model in (without, waiting):
        leader_driving_off(model, 2.0)
        model.eval()
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=0.6, heading=WEST)
    queue = scene(crossing_road(), [agent("car", 0.0, 12.0, speed=3.0), walker], focal_agent=focal(speed=6.0))
    free = scene(crossing_road(), [agent("car", 0.0, 12.0, speed=3.0)], focal_agent=focal(speed=6.0))
    waits = predict_samples(waiting, [queue], seed=2)[0]
    drives_off = predict_samples(without, [queue], seed=2)[0]
    assert {m.agent for m in waits.mode_leaders if m is not None} == {"car"}
    assert {m.walker_agent for m in waits.mode_leaders if m is not None} == {"walker"}
    # while the walker crosses (until 5.5 s at 0.6 m/s) the car waits in front of it, the modes behind the car
    held = 26.0 - PEDESTRIAN_CLEARANCE_M - CAR_LENGTH_M - LEADER_CAP_MARGIN_M
    assert waits.modes[:, :11, 1].max() < held + 1e-3
    assert drives_off.modes[:, 5, 1].max() > held + 3.0
    assert waits.modes[:, -1, 1].max() > held + 1.0  # then it goes, and the queue with it
    assert waits.modes[:, -1, 1].max() < drives_off.modes[:, -1, 1].max() - 5.0
    a, b = (predict_samples(m, [free], seed=2)[0] for m in (without, waiting))
    np.testing.assert_array_equal(a.modes, b.modes)  # no walker beyond the car: nothing changes
    assert_alone_as_in_a_batch(waiting, [queue, free, stopped_car_ahead(25.0)])


def test_waiting_for_walkers_needs_the_yielding_decoder_with_a_leader_cap():
    from xhgp.model.config import ModelConfig

    for config in (
        dict(decoder="yielding", leader_waits_for_walkers=True),
        dict(decoder="car_following", leader_waits_for_walkers=True),
    ):
        with pytest.raises(
            ValueError, match="leader_waits_for_walkers needs decoder: yielding with yielding_cap"
        ):
            ModelConfig(**config)
    ModelConfig(decoder="yielding", yielding_cap="leader", leader_waits_for_walkers=True)


def test_a_parked_leader_stays_where_a_stopped_one_drives_off_once_the_attribute_head_learns_it(
    moving_leader_model,
):
    from xhgp.data.agent_attributes import attribute_code

    plain = moving_leader_model
    config = dataclasses.replace(plain.config, yielding_cap="leader_until_clear")
    weights = {k: v for k, v in plain.state_dict().items() if not k.startswith("decoder.idm.")}
    without = XHGP(config)
    without.load_state_dict(weights, strict=True)
    seeing = XHGP(dataclasses.replace(config, leader_sees_attribute=True))
    missing, unexpected = seeing.load_state_dict(weights, strict=False)
    assert not unexpected and missing and all(k.startswith("decoder.leader_attribute.") for k in missing)
    without.eval(), seeing.eval()

    def standing(attribute: str):
        car = dataclasses.replace(agent("car", 0.0, 20.0), attribute=attribute)
        return scene(straight_road().lanes, [car], focal_agent=focal(speed=13.0))

    parked, stopped = standing("vehicle.parked"), standing("vehicle.stopped")
    for sc in (parked, stopped):  # at nought: the head as it was, bit for bit
        a, b = (predict_samples(m, [sc], seed=2)[0] for m in (without, seeing))
        np.testing.assert_array_equal(a.modes, b.modes)
        assert a.mode_leaders == b.mode_leaders
    leader_driving_off(seeing, 2.0)  # every leader drives off, as a queue's head at a light does
    parked_code = attribute_code("vehicle.parked")
    with torch.no_grad():  # unless it is parked: a large negative offset for that one-hot input
        first, last = seeing.decoder.leader_attribute.mlp[0], seeing.decoder.leader_attribute.mlp[2]
        first.weight.zero_(), first.bias.zero_()
        first.weight[0, parked_code] = 1.0
        last.weight.zero_()
        last.weight[0, 0] = -1.0 * math.atanh(2.0 / 3.0)  # cancels the drive-off for a parked leader
    stays, drives_off = (predict_samples(seeing, [sc], seed=2)[0] for sc in (parked, stopped))
    assert all(abs(m.acceleration_mps2) < 1e-5 for m in stays.mode_leaders if m is not None)
    assert all(m.acceleration_mps2 > 1.9 for m in drives_off.mode_leaders if m is not None)
    behind_parked = 20.0 - CAR_LENGTH_M - LEADER_CAP_MARGIN_M
    assert stays.modes[:, -1, 1].max() <= behind_parked + 1e-3  # every mode stays behind the parked car
    assert drives_off.modes[:, -1, 1].max() > behind_parked + 5.0
    assert_alone_as_in_a_batch(seeing, [parked, stopped, stopped_car_ahead(25.0)])


def test_seeing_the_attribute_needs_the_yielding_decoder_with_predicted_leader_motion_and_graphs_with_it(
    moving_leader_model,
):
    from xhgp.errors import UserError
    from xhgp.graph import build_heterograph
    from xhgp.model.config import ModelConfig

    for config in (
        dict(decoder="yielding", leader_sees_attribute=True),
        dict(decoder="car_following", leader_motion="predicted", leader_sees_attribute=True),
    ):
        with pytest.raises(
            ValueError, match="leader_sees_attribute needs decoder: yielding and leader_motion"
        ):
            ModelConfig(**config)
    seeing = XHGP(dataclasses.replace(moving_leader_model.config, leader_sees_attribute=True)).eval()
    graph = build_heterograph(stopped_car_ahead(20.0))
    del graph["vehicle"].attribute
    with pytest.raises(UserError, match="reads each agent's nuScenes attribute, which this graph lacks"):
        seeing(graph, torch.Generator().manual_seed(0))
