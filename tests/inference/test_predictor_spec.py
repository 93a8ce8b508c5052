"""`--predictor SPEC`: every kind of SPEC loads, and a predictor that is broken or returns what the lab
cannot use is one PredictorError naming it and the sample."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest

from xhgp.inference import InferenceInput, Prediction, XHGPPredictor
from xhgp.inference.predictor_spec import PredictorError, load_predictor


def test_shipped_names_physics_and_a_users_module_load(demo_scenes):
    assert isinstance(load_predictor("xhgp-town").inner, XHGPPredictor)
    assert load_predictor("physics:cv").name == "physics-cv"
    user = load_predictor("examples.constant_acceleration:ConstantAcceleration")
    p = user.predict([InferenceInput(s) for s in demo_scenes[:3]], seed=0)
    assert [x.token for x in p] == [s.token for s in demo_scenes[:3]]
    assert all(x.modes.shape[1:] == (12, 2) and abs(x.probabilities.sum() - 1) < 1e-6 for x in p)


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """A module `broken_predictors` with predictors that return bad predictions."""
    (tmp_path / "broken_predictors.py").write_text(
        textwrap.dedent("""
        import numpy as np
        from xhgp.inference import Prediction

        class Base:
            capabilities = frozenset()
            identity = "test"
            def predict(self, inputs, seed):
                return [self.one(i.scene, seed) for i in inputs]

        class WrongShape(Base):
            name = "wrong-shape"
            def one(self, scene, seed):
                m = np.zeros((2, 6, 2))
                return Prediction.of_modes(scene.token, seed, m, m, np.full(2, 0.5))

        class NaNModes(Base):
            name = "nan-modes"
            def one(self, scene, seed):
                m = np.full((1, 12, 2), np.nan)
                return Prediction.of_modes(scene.token, seed, m, m, np.ones(1))

        class NotADistribution(Base):
            name = "not-a-distribution"
            def one(self, scene, seed):
                m = np.zeros((2, 12, 2))
                return Prediction.of_modes(scene.token, seed, m, m, np.array([0.9, 0.9]))

        class Raises(Base):
            name = "raises"
            def one(self, scene, seed):
                raise RuntimeError("out of memory")

        class BadName(Base):
            name = "has spaces"

        def not_a_predictor():
            return 42
    """)
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "broken_predictors"
    sys.modules.pop("broken_predictors", None)


@pytest.mark.parametrize(
    ("attr", "message"),
    [
        ("WrongShape", "modes have shape [2, 6, 2]; expected [K, 12, 2]"),
        ("NaNModes", "NaN or infinite"),
        ("NotADistribution", "are not a distribution"),
        ("Raises", "raised RuntimeError: out of memory"),
    ],
)
def test_a_bad_prediction_is_one_error_naming_the_predictor_and_sample(
    user_module, attr, message, demo_scenes
):
    predictor = load_predictor(f"{user_module}:{attr}")
    with pytest.raises(PredictorError) as exc:
        predictor.predict([InferenceInput(demo_scenes[0])], seed=0)
    assert message in str(exc.value) and f"predictor {predictor.name} ({user_module}:{attr})" in str(
        exc.value
    )


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("no_such_module_here:Model", "cannot import 'no_such_module_here'"),
        ("broken_predictors:Missing", "has no 'Missing'"),
        ("broken_predictors:not_a_predictor", "lacks name, capabilities, identity, predict"),
        ("broken_predictors:BadName", "name 'has spaces' must be"),
        ("physics:kalman", "no such physics baseline"),
        ("no-such-checkpoint", "not a checkpoint file, a shipped checkpoint"),
    ],
)
def test_a_spec_that_cannot_be_loaded_is_one_clear_error(user_module, spec, message):
    with pytest.raises(PredictorError, match=None) as exc:
        load_predictor(spec)
    assert message in str(exc.value) and spec in str(exc.value)


def test_a_file_path_spec_loads_the_file(tmp_path, demo_scenes):
    path = tmp_path / "mine.py"
    path.write_text("from examples.constant_acceleration import ConstantAcceleration as Mine\n")
    assert load_predictor(f"{path}:Mine").name == "const-accel-lane"


def test_of_modes_makes_a_prediction_without_traversals():
    p = Prediction.of_modes("a_b", 0, np.zeros((1, 12, 2)), np.zeros((1, 12, 2)), np.ones(1))
    assert p.samples == 1 and p.traversals == () and p.edge_probabilities == {} and np.isnan(p.bc_loss)


def test_an_entry_point_of_the_group_loads(monkeypatch):
    from importlib.metadata import EntryPoint

    import xhgp.inference.predictor_spec as spec_module

    point = EntryPoint(
        "const-accel", "examples.constant_acceleration:ConstantAcceleration", "xhgp.predictors"
    )
    monkeypatch.setattr(
        spec_module, "entry_points", lambda group: [point] if group == "xhgp.predictors" else []
    )
    assert load_predictor("const-accel").name == "const-accel-lane"
