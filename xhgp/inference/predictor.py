"""The predictor protocol: anything that turns compiled inputs into typed `Prediction`s.

XHGP is one implementation (`XHGPPredictor`, through `predict_samples`), the devkit's physics baselines are
others (`xhgp.inference.physics`), and a user's model is one more, loaded by `--predictor module:callable`
(`xhgp.inference.predictor_spec`, docs/predictors.md). Every runner command reads predictions through this
protocol only, so a report or an expectation never depends on which model made them.

A predictor declares what it can give (`Capability`): a quantity that needs what it cannot give (route
probabilities from a model without lane-graph traversals, attention, explanations) is reported as "not
available for this predictor" - neither passed nor failed.

The per-sample random stream contract holds for every stochastic predictor: an input's prediction depends
only on its Scene, its graph, its run seed and its stream key (`InferenceInput.stream_key`), never on the
other inputs of the call, so a counterfactual predicted on its factual sample's stream sees the same
random draws.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from xhgp.graph import build_heterograph
from xhgp.graph_digest import graph_digest
from xhgp.inference.predict import InferenceInput, predict_samples
from xhgp.inference.prediction import Prediction

if TYPE_CHECKING:
    from xhgp.model.xhgp import XHGP


class Capability(StrEnum):
    """What a predictor's `Prediction`s carry beyond modes and probabilities."""

    TRAVERSALS = "traversals"  # sampled lane-graph traversals, policy and goal probabilities, BC loss
    ATTENTION = "attention"  # object- and type-level attention weights
    EXPLANATIONS = "explanations"  # a differentiable model `xhgp.explain` can explain (XHGP only)
    STOCHASTIC = "stochastic"  # predictions depend on the run seed (else the noise floor is 0)
    TRUE_FUTURE = "true_future"  # the ground truth itself, filled in by the runner (inference.true_future)


@runtime_checkable
class Predictor(Protocol):
    """name: a short id used in reports, goldens and study keys (letters, digits, '-', '_', '.');
    capabilities: what its predictions carry; identity: a string that changes whenever its predictions may
    change (a checkpoint's digest, a version), so stored study rows are never reused across models."""

    name: str
    capabilities: frozenset[Capability]
    identity: str

    def predict(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        """One `Prediction` per input, in order; `seed` is the run seed of inputs without their own."""
        ...


@dataclass(frozen=True)
class PredictorInfo:
    """What a report says about the predictor that made it."""

    name: str
    kind: str  # "xhgp", "physics" or "user"
    identity: str
    capabilities: tuple[str, ...]


def info_of(predictor: Predictor) -> PredictorInfo:
    """The report's description of `predictor`: name, kind, identity and capabilities."""
    kind = getattr(predictor, "kind", "user")
    return PredictorInfo(
        predictor.name, kind, predictor.identity, tuple(sorted(c.value for c in predictor.capabilities))
    )


SHARING_WINDOW = 256  # inputs whose graphs are built and compared together (a sample's variants lie together)


class XHGPPredictor:
    """An XHGP checkpoint as a predictor: `predict_samples` with this predictor's sample count and batch size."""

    kind = "xhgp"
    capabilities = frozenset(
        {Capability.TRAVERSALS, Capability.ATTENTION, Capability.EXPLANATIONS, Capability.STOCHASTIC}
    )

    def __init__(
        self,
        model: XHGP,
        checkpoint: Path,
        digest: str,
        name: str | None = None,
        samples: int | None = None,
        batch_size: int = 32,
    ) -> None:
        self.model = model
        self.checkpoint = Path(checkpoint)
        self.name = name or self.checkpoint.stem
        self.identity = digest
        self.samples = samples
        self.batch_size = batch_size

    @property
    def samples_per_prediction(self) -> int:
        """Trajectories sampled per prediction: the predictor's `samples`, else the model's samples_eval."""
        return self.samples or self.model.config.samples_eval

    def predict(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        """Predictions of `inputs` in order. Inputs of one sample whose graphs hold the same content
        (`graph_digest`), on the same stream at the same seed, are predicted once and share that (read-only)
        Prediction: XHGP reads only its graph, stream and seed, so the numbers are those of each alone.
        Inputs are taken SHARING_WINDOW at a time, so a long sweep holds that many graphs, not all."""
        out: list[Prediction] = []
        for start in range(0, len(inputs), SHARING_WINDOW):
            out += self._predict_sharing(inputs[start : start + SHARING_WINDOW], seed)
        return out

    def _predict_sharing(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        graphs = [i.graph if i.graph is not None else build_heterograph(i.scene) for i in inputs]
        first: dict[tuple, int] = {}
        unique: list[InferenceInput] = []
        where = []
        for item, graph in zip(inputs, graphs, strict=True):
            key = (
                graph_digest(graph),
                item.scene.token,
                item.stream_key,
                seed if item.seed is None else item.seed,
            )
            if key not in first:
                first[key] = len(unique)
                unique.append(replace(item, graph=graph))
            where.append(first[key])
        predicted = predict_samples(self.model, unique, seed, self.samples, self.batch_size)
        for k, uses in Counter(where).items():  # a shared Prediction: nobody may change it for the others
            if uses == 1:
                continue
            for array in (predicted[k].modes, predicted[k].modes_global, predicted[k].probabilities):
                array.flags.writeable = False
        return [predicted[k] for k in where]
