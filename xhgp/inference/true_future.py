"""`--predictor true-future`: the true future as a one-mode prediction, a reference beside the models - the
recorded future for a factual sample, the re-simulated one for a variant with world edits. It predicts
nothing by itself: the runner of `xhgp cf run` and `xhgp cf search`, which has each variant's ground truth,
builds its predictions (`runner.true_futures`); anywhere else it is refused."""

from __future__ import annotations

from collections.abc import Sequence

from xhgp.errors import UserError
from xhgp.inference.predict import InferenceInput
from xhgp.inference.prediction import Prediction
from xhgp.inference.predictor import Capability

TRUE_FUTURE_SPEC = "true-future"


class TrueFuturePredictor:
    """The marker the runner recognises (its one capability): it has no model and no inputs of its own."""

    name = TRUE_FUTURE_SPEC
    identity = "the recorded or re-simulated future (xhgp ground truth)"
    capabilities = frozenset({Capability.TRUE_FUTURE})

    def predict(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        raise UserError(
            f"--predictor {TRUE_FUTURE_SPEC}: the true future is given by `xhgp cf run` and `xhgp cf search`, "
            "which re-simulate each variant; studies and faithfulness compare against it already"
        )
