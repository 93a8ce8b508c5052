"""The step every counterfactual measure shares, written once: predict each factual sample and each of its
variants, every variant on its factual sample's random stream, so that a difference between the two is the
edit's and not the sampler's. `cf run`, the study worker and faithfulness score and diff what comes out.

A prediction depends only on its graph, its stream and the seed (never on its batch), so the inputs can go to
the predictor in any grouping; they go in one call, or in chunks with a progress bar for a long list.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from torch_geometric.data import HeteroData
from tqdm import tqdm

from dsl.compiler import CompiledVariant
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.inference import InferenceInput, Prediction
from xhgp.inference.predictor import Predictor


@dataclass(frozen=True)
class PairedPredictions:
    """`factual`: each factual sample's prediction at the run seed, by sample token; `noise`: the same at each
    noise seed (one dict per seed); `variants`: one prediction per variant, in the order given (None where it
    could not be predicted and the caller keeps going); `failures`: variant index -> why not."""

    factual: dict[str, Prediction]
    noise: tuple[dict[str, Prediction], ...]
    variants: tuple[Prediction | None, ...]
    failures: dict[int, str]


def paired_inputs(
    bases: Mapping[str, Scene],
    variants: Sequence[CompiledVariant],
    seed: int,
    noise_seeds: Sequence[int] = (),
    graphs: Mapping[str, HeteroData] | None = None,
) -> list[InferenceInput]:
    """The factual samples at the run seed and at each noise seed, then every variant on its factual sample's
    stream (`graphs`: prebuilt factual graphs by token, else built when predicted)."""
    graphs = graphs or {}
    inputs = [
        InferenceInput(scene, graphs.get(token), seed=s)
        for s in (seed, *noise_seeds)
        for token, scene in bases.items()
    ]
    return inputs + [InferenceInput(c.scene, c.graph, stream=c.base.token) for c in variants]


def predict_factual_and_variants(
    predictor: Predictor,
    bases: Mapping[str, Scene],
    variants: Sequence[CompiledVariant],
    seed: int,
    noise_seeds: Sequence[int] = (),
    graphs: Mapping[str, HeteroData] | None = None,
    keep_going: bool = False,
    chunk: int | None = None,
    progress: bool = False,
) -> PairedPredictions:
    """Predict `bases` (factual Scenes by token) and `variants` (each compiled onto one of them) with
    `predictor`. A variant that cannot be predicted raises, or with `keep_going` becomes None with its message
    in `failures`; a factual sample that cannot be predicted always raises. `chunk` inputs per call to the
    predictor (default: all in one), counted by a progress bar when `progress`."""
    inputs = paired_inputs(bases, variants, seed, noise_seeds, graphs)
    n_factual = len(inputs) - len(variants)
    try:
        predictions: list[Prediction | None] = _predict(predictor, inputs, seed, chunk, progress)
        failures: dict[int, str] = {}
    except UserError:
        if not keep_going:
            raise
        predictions, failures = _one_by_one(predictor, inputs, seed, n_factual)
    per_seed = [
        dict(zip(bases, predictions[k * len(bases) : (k + 1) * len(bases)], strict=True))
        for k in range(1 + len(noise_seeds))
    ]
    return PairedPredictions(per_seed[0], tuple(per_seed[1:]), tuple(predictions[n_factual:]), failures)


def _predict(
    predictor: Predictor, inputs: list[InferenceInput], seed: int, chunk: int | None, progress: bool
) -> list[Prediction]:
    if chunk is None and not progress:
        return list(predictor.predict(inputs, seed))
    size = chunk or len(inputs) or 1
    out: list[Prediction] = []
    with tqdm(
        total=len(inputs), desc=f"predict {predictor.name}", unit="sample", disable=not progress
    ) as bar:
        for start in range(0, len(inputs), size):
            out += predictor.predict(inputs[start : start + size], seed)
            bar.update(len(inputs[start : start + size]))
    return out


def _one_by_one(
    predictor: Predictor, inputs: list[InferenceInput], seed: int, n_factual: int
) -> tuple[list[Prediction | None], dict[int, str]]:
    """Each input alone, so that one that cannot be predicted loses only itself."""
    out: list[Prediction | None] = []
    failures: dict[int, str] = {}
    for i, item in enumerate(inputs):
        try:
            out.append(predictor.predict([item], seed)[0])
        except UserError as exc:
            if i < n_factual:
                raise
            out.append(None)
            failures[i - n_factual] = str(exc)
    return out, failures
