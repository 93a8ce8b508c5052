"""Explanations of a car-following XHGP: every method runs through the rollout, the frozen decode reproduces
the modes, and each explanation names the agent in the way of the explained mode - with the first leader
only, and with the binding leader and the leaders' predicted motion."""

from __future__ import annotations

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
