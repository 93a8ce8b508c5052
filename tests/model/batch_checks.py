"""The one check every decoder's tests share: a prediction does not depend on its batch."""

from __future__ import annotations

import numpy as np

from xhgp.inference import predict_samples


def assert_alone_as_in_a_batch(model, scenes, seed: int = 3) -> None:
    """Each of `scenes` predicted alone gives bit for bit the modes, probabilities and modes' leaders it gets
    in one batch."""
    batched = predict_samples(model, scenes, seed=seed, batch_size=len(scenes))
    for i, one in enumerate(scenes):
        alone = predict_samples(model, [one], seed=seed, batch_size=1)[0]
        np.testing.assert_array_equal(alone.modes, batched[i].modes)
        np.testing.assert_array_equal(alone.probabilities, batched[i].probabilities)
        assert alone.mode_leaders == batched[i].mode_leaders
