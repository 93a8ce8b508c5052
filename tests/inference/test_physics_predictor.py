"""The physics predictors read the Scene and call the devkit's own path functions: on a factual Scene they
give exactly what the devkit's ConstantVelocityHeading and PhysicsOracle give by token."""

from __future__ import annotations

import numpy as np
import pytest
from nuscenes.prediction.models.physics import ConstantVelocityHeading, PhysicsOracle

from xhgp.inference import Capability, InferenceInput
from xhgp.inference.physics import PhysicsPredictor
from xhgp.inference.predictor_spec import load_predictor


@pytest.mark.parametrize(("which", "devkit"), [("cv", ConstantVelocityHeading), ("oracle", PhysicsOracle)])
def test_physics_predictors_equal_the_devkit_on_factual_scenes(which, devkit, demo_extractor, demo_scenes):
    baseline = devkit(6, demo_extractor.helper)
    predictions = PhysicsPredictor(which).predict([InferenceInput(s) for s in demo_scenes], seed=0)
    for scene, p in zip(demo_scenes, predictions, strict=True):
        expected = np.asarray(baseline(scene.token).prediction)  # [1, 12, 2] global
        np.testing.assert_allclose(p.modes_global, expected, atol=1e-6)
        np.testing.assert_allclose(p.modes, scene.to_local(expected), atol=1e-4)
        assert p.probabilities.tolist() == [1.0]


def test_physics_predictions_ignore_the_seed_and_carry_no_traversals(demo_scenes):
    predictor = load_predictor("physics:oracle")
    assert predictor.capabilities == frozenset() and Capability.STOCHASTIC not in predictor.capabilities
    a = predictor.predict([InferenceInput(demo_scenes[0])], seed=0)[0]
    b = predictor.predict([InferenceInput(demo_scenes[0], seed=7)], seed=0)[0]
    np.testing.assert_array_equal(a.modes, b.modes)
    assert a.traversals == () and a.attention == () and np.isnan(a.bc_loss)
