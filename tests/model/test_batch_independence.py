"""A sample's prediction depends on its graph and its seed only, never on the rest of its batch."""

from __future__ import annotations

import numpy as np
import pytest

from xhgp.inference import Prediction, predict_samples
from xhgp.model.checkpoint import SHIPPED_CHECKPOINT, load_checkpoint

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


@pytest.fixture(scope="module")
def shipped_model():
    return load_checkpoint(SHIPPED_CHECKPOINT)[0]


@pytest.fixture(scope="module")
def scenes32(demo_extractor, demo_tokens):
    return [demo_extractor.scene(t) for t in demo_tokens[::23][:32]]


def assert_same(a: Prediction, b: Prediction) -> None:
    assert a.token == b.token
    np.testing.assert_array_equal(a.modes, b.modes)  # bit-identical on the CPU
    np.testing.assert_array_equal(a.probabilities, b.probabilities)
    assert a.traversals == b.traversals
    assert a.edge_probabilities == b.edge_probabilities
    assert a.bc_loss == b.bc_loss
    for la, lb in zip(a.attention, b.attention, strict=True):
        for rel, ea in la.edges.items():
            assert (ea.sources, ea.destinations) == (lb.edges[rel].sources, lb.edges[rel].destinations)
            np.testing.assert_array_equal(ea.weights, lb.edges[rel].weights)


def test_alone_first_or_last_in_a_batch_of_32_gives_the_same_prediction(shipped_model, scenes32):
    assert len(scenes32) == 32
    batched = predict_samples(shipped_model, scenes32, seed=0, batch_size=32)
    rotated = predict_samples(shipped_model, scenes32[1:] + scenes32[:1], seed=0, batch_size=32)
    for i in (0, 7, 31):
        alone = predict_samples(shipped_model, [scenes32[i]], seed=0, batch_size=1)[0]
        assert_same(alone, batched[i])
    assert_same(batched[0], rotated[-1])  # first, then last
    assert_same(batched[31], rotated[30])
    pairs = predict_samples(shipped_model, scenes32[:6], seed=0, batch_size=2)
    for a, b in zip(pairs, batched[:6], strict=True):
        assert_same(a, b)


def test_the_seed_changes_the_samples(shipped_model, scenes32):
    a = predict_samples(shipped_model, scenes32[:2], seed=0)
    b = predict_samples(shipped_model, scenes32[:2], seed=1)
    assert not np.array_equal(a[0].modes, b[0].modes)
