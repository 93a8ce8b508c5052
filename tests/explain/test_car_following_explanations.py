"""Explanations of a car-following XHGP: every method runs through the rollout, the frozen decode reproduces
the modes, and each explanation names the agent in the way of the explained mode - with the first leader
only, and with the binding leader and the leaders' predicted motion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from tests.scene_builders import agent, focal, scene, straight_road
from xhgp.explain import METHODS, FrozenSample, Target, explain_frozen
from xhgp.graph import build_heterograph
from xhgp.model.config import ModelConfig
from xhgp.model.xhgp import XHGP

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


@pytest.fixture(
    scope="module",
    params=[{}, {"follow": "binding", "leader_motion": "predicted"}],
    ids=["first-leader", "binding-predicted-leader"],
)
def frozen(request):
    torch.manual_seed(0)
    config = ModelConfig(decoder="car_following", samples_train=20, samples_eval=60, **request.param)
    model = XHGP(config).eval()
    walker = agent("walker", 4.0, 12.0, category="human.pedestrian.adult")
    sc = scene(straight_road().lanes, [agent("stopped", 0.0, 25.0), walker], focal_agent=focal(speed=12.0))
    return FrozenSample.of(model, sc, build_heterograph(sc), seed=0)


def test_the_frozen_decode_reproduces_each_mode(frozen):
    target = Target.parse("best", frozen)
    with torch.no_grad():
        one_mode = target.evaluate(frozen, target.replicate(frozen, 2))
    for row in one_mode:
        torch.testing.assert_close(row.view(12, 2), frozen.modes[target.mode], atol=1e-4, rtol=0)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_explains_a_car_following_model_and_names_the_agent_in_the_way(frozen, method):
    e = explain_frozen(frozen, method, "best", seed=0)
    values = np.concatenate([edges.values for edges in e.edges.values()])
    assert values.size and np.isfinite(values).all()
    leader = e.details["in_the_way"]
    expected = frozen.prediction.mode_leaders[e.details["mode"]]
    assert (leader is None) == (expected is None)
    if leader is not None:
        assert leader["agent"] == "stopped" and leader["gap_m"] == pytest.approx(20.5, abs=1e-3)


def test_an_explanation_names_the_walker_the_leader_of_the_mode_has_beyond_it():
    from tests.model.test_in_the_way import PEDESTRIAN_CATEGORY, WEST, crossing_road
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint

    paper, _ = load_checkpoint(resolve_checkpoint("xhgp-town"))  # trained paths reach the crossing
    config = dataclasses.replace(
        paper.config,
        decoder="yielding",
        follow="queue",
        leader_motion="predicted",
        yielding_cap="leader_until_clear",
        leader_sees_walkers=True,
        samples_eval=60,
    )
    torch.manual_seed(0)
    model = XHGP(config)
    model.load_state_dict(paper.state_dict(), strict=False)
    model.eval()
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    sc = scene(crossing_road(), [agent("car", 0.0, 12.0), walker], focal_agent=focal(speed=6.0))
    e = explain_frozen(FrozenSample.of(model, sc, build_heterograph(sc), seed=0), "attention", "best", seed=0)
    leader = e.details["in_the_way"]
    assert leader["agent"] == "car" and leader["walker_agent"] == "walker"


def test_the_explain_command_says_who_is_in_the_way_and_what_its_leader_waits_for():
    from xhgp.cli.explain import in_the_way_line

    assert in_the_way_line(None) == "in the way of the explained mode: nothing"
    leader = {"agent": "car", "gap_m": 7.5, "speed_mps": 0.0, "share": 0.9, "acceleration_mps2": -1.25}
    assert in_the_way_line({**leader, "walker_agent": "walker", "queue_agent": None}) == (
        "in the way of the explained mode: car (7.5 m ahead along the path at 0.0 m/s, for 90% of the mode's "
        "samples), predicted to change speed at -1.2 m/s^2; its leader has walker walking across beyond it"
    )
