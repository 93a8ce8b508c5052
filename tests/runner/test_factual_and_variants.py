"""The factual-and-variants step: every variant on its factual sample's stream, the noise seeds on the
factual samples only, predictions handed back by sample and by variant, and a variant that cannot be
predicted either raising or, when the caller keeps going, losing only itself."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from runner.factual_and_variants import predict_factual_and_variants
from tests.scene_builders import straight_road
from xhgp.errors import UserError
from xhgp.inference import Prediction


class Recording:
    """A predictor that predicts its inputs' (token, stream, seed) as text in the token, and fails on a
    Scene whose token says so."""

    name = "recording"

    def __init__(self) -> None:
        self.calls: list[int] = []

    def predict(self, inputs, seed):
        self.calls.append(len(inputs))
        if any(item.scene.token.startswith("broken") for item in inputs):
            raise UserError("cannot predict a broken scene")
        modes = np.zeros((1, 12, 2))
        return [
            Prediction.of_modes(
                f"{item.scene.token}|{item.stream_key}|{seed if item.seed is None else item.seed}",
                seed,
                modes,
                modes,
                np.ones(1),
            )
            for item in inputs
        ]


def _named(scene, token: str):
    instance, sample = token.split("_")
    return replace(scene, instance_token=instance, sample_token=sample)


def _scenes():
    a = _named(straight_road(), "a_sample")
    b = _named(straight_road(), "b_sample")
    edited = [
        SimpleNamespace(scene=_named(a, "a_edit1"), graph=None, base=a),
        SimpleNamespace(scene=_named(b, "b_edit1"), graph=None, base=b),
        SimpleNamespace(scene=_named(a, "a_edit2"), graph=None, base=a),
    ]
    return {"a_sample": a, "b_sample": b}, edited


def test_variants_share_their_factual_samples_stream_and_noise_seeds_touch_factuals_only():
    bases, variants = _scenes()
    paired = predict_factual_and_variants(Recording(), bases, variants, seed=4, noise_seeds=(5, 6))
    assert {t: p.token for t, p in paired.factual.items()} == {
        "a_sample": "a_sample|a_sample|4",
        "b_sample": "b_sample|b_sample|4",
    }
    assert [n["b_sample"].token for n in paired.noise] == ["b_sample|b_sample|5", "b_sample|b_sample|6"]
    assert [p.token for p in paired.variants] == [
        "a_edit1|a_sample|4",
        "b_edit1|b_sample|4",
        "a_edit2|a_sample|4",
    ]
    assert paired.failures == {}


def test_chunks_change_the_calls_not_the_predictions():
    bases, variants = _scenes()
    whole, chunked = Recording(), Recording()
    one = predict_factual_and_variants(whole, bases, variants, seed=0)
    two = predict_factual_and_variants(chunked, bases, variants, seed=0, chunk=2)
    assert whole.calls == [5] and chunked.calls == [2, 2, 1]
    assert [p.token for p in one.variants] == [p.token for p in two.variants]


def test_a_variant_that_cannot_be_predicted_raises_or_alone_fails_when_keeping_going():
    bases, variants = _scenes()
    variants[1] = SimpleNamespace(
        scene=_named(variants[1].scene, "broken_edit"), graph=None, base=variants[1].base
    )
    with pytest.raises(UserError, match="broken"):
        predict_factual_and_variants(Recording(), bases, variants, seed=0)
    paired = predict_factual_and_variants(Recording(), bases, variants, seed=0, keep_going=True)
    assert paired.variants[1] is None and "broken" in paired.failures[1]
    assert paired.variants[0] is not None and paired.variants[2] is not None


def test_a_factual_sample_that_cannot_be_predicted_always_raises():
    bases, variants = _scenes()
    bases["a_sample"] = _named(bases["a_sample"], "broken_sample")
    with pytest.raises(UserError):
        predict_factual_and_variants(Recording(), bases, variants, seed=0, keep_going=True)
