"""`run_file`: a scenario file -> `RunResult` (the Python API under `xhgp cf run`).

The factual sample and every variant go through each predictor in one call, each variant with its
factual sample's random stream, so what differs between them comes from the edit, not from sampling. The
factual sample is predicted again at `noise_seeds` other run seeds: the spread those predictions show is
the noise floor every change is reported next to.

A file that cannot be compiled (bad YAML, schema, selectors, expectations, implausible edits) raises
`ScenarioError` with every problem, located, before any model runs. With `keep_going`, a variant that
cannot be compiled or predicted becomes a failed `VariantResult` instead.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from dsl.compiler import CompiledVariant, SceneProvider, compile_variant
from dsl.compose import load_document
from dsl.scenario import Scenario
from dsl.sweeps import Variant, expand
from runner.defaults import DEFAULT_NOISE_SEEDS, MAX_NOISE_SEEDS
from runner.diff import agent_clearances, diff, identical, noise_spread, scored
from runner.explanations import explanation_diff
from runner.factual_and_variants import predict_factual_and_variants
from runner.ground_truth import NONE, GroundTruth, ground_truths
from runner.results import GroundTruthResult, NoiseFloor, RunResult, RunStatus, SampleResult, VariantResult
from runner.single.expect import Evaluation, Side, evaluate
from runner.true_futures import true_futures
from xhgp.data.provider import Dataset
from xhgp.errors import UserError
from xhgp.explain import Explanation, FrozenSample, explain_frozen
from xhgp.graph import build_heterograph
from xhgp.inference import Prediction
from xhgp.inference.predictor import Capability, Predictor, PredictorInfo, XHGPPredictor, info_of
from xhgp.inference.predictor_spec import check_distinct_names, checkpoint_predictor, load_predictor
from xhgp.inference.true_future import TRUE_FUTURE_SPEC
from xhgp.metrics.accuracy import AccuracyScorer
from xhgp.metrics.measures import TRUTH_METRICS  # the off-road rate reads no truth
from xhgp.problems import ScenarioError
from xhgp.synth.resim_bundle import ResimBundle, open_bundle

if TYPE_CHECKING:
    from xhgp.model.xhgp import XHGP


@dataclass
class Runner:
    """Predictors and the datasets they run on; `run` turns a scenario file into a `RunResult` per predictor.

    predictors: what predicts (`xhgp.inference.Predictor`: XHGP checkpoints, physics baselines, a user's
    model); every predictor sees the same compiled variants and the same re-simulated ground truth, compiled
    and simulated once. seed: overrides every file's `model_seed`; noise_seeds: how many other run seeds
    give the noise floor; explain: an explanation method (`xhgp.explain.METHODS`) that explains the factual
    and every counterfactual prediction's `explain_target` (predictors that can be explained only), None for
    none; resimulate: give variants with world edits their true counterfactual future by re-simulating the
    town (runner.ground_truth) where the dataroot allows; resimulators: {dataroot: Resimulator}, kept across
    runs (`runner.resim_warmup.warm_resimulators` gives ones already replaying) and stopped by `close`."""

    predictors: tuple[Predictor, ...]
    provider: SceneProvider = field(default_factory=SceneProvider)
    noise_seeds: int = DEFAULT_NOISE_SEEDS
    seed: int | None = None
    keep_going: bool = False
    explain: str | None = None
    explain_target: str = "best"
    resimulate: bool = True
    _scorers: dict = field(default_factory=dict, repr=False)
    _bundles: dict[str, ResimBundle | None] = field(default_factory=dict, repr=False)
    resimulators: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not 0 <= self.noise_seeds <= MAX_NOISE_SEEDS:
            raise UserError(f"noise seeds: {self.noise_seeds}; give 0 to {MAX_NOISE_SEEDS}")
        if not isinstance(self.predictors, (tuple, list)):
            self.predictors = (self.predictors,)
        self.predictors = tuple(self.predictors)
        if not self.predictors:
            raise UserError("no predictor to run")
        check_distinct_names(self.predictors)
        if not self.resimulate and any(Capability.TRUE_FUTURE in p.capabilities for p in self.predictors):
            raise UserError(f"--predictor {TRUE_FUTURE_SPEC} needs re-simulation: drop --no-resim")

    @classmethod
    def from_checkpoint(
        cls, checkpoint: Path | None = None, samples: int | None = None, batch_size: int = 32, **kwargs
    ) -> Runner:
        """A Runner predicting with one checkpoint (None: the shipped default); `kwargs` go to the Runner."""
        return cls((checkpoint_predictor(checkpoint, samples, batch_size),), **kwargs)

    @classmethod
    def from_specs(
        cls, specs: list[str], samples: int | None = None, batch_size: int = 32, **kwargs
    ) -> Runner:
        """Predictors by `--predictor` SPEC (xhgp.inference.predictor_spec); no spec: the shipped checkpoint."""
        predictors = [load_predictor(s, samples, batch_size) for s in specs] or [
            checkpoint_predictor(None, samples, batch_size)
        ]
        return cls(tuple(predictors), **kwargs)

    @property
    def predictor(self) -> Predictor:
        """The runner's one predictor (an error when it has several: use `run_all`)."""
        if len(self.predictors) != 1:
            raise UserError(f"this runner has {len(self.predictors)} predictors; use run_all")
        return self.predictors[0]

    @property
    def model(self) -> XHGP:
        """The XHGP model of the runner's one predictor."""
        return _unwrapped(self.predictor).model

    def scorer(self, dataset: Dataset) -> AccuracyScorer:
        """The devkit accuracy scorer of `dataset`, made once per dataset."""
        key = id(dataset)
        if key not in self._scorers:
            self._scorers[key] = AccuracyScorer(dataset.extractor.helper)
        return self._scorers[key]

    def compile(self, path: Path) -> tuple[list[Variant], list[CompiledVariant | VariantResult]]:
        """Every variant of the file, compiled (or, with keep_going, failed results)."""
        source = load_document(path)
        variants = expand(source)
        compiled: list[CompiledVariant | VariantResult] = []
        problems = []
        for v in variants:
            try:
                compiled.append(compile_variant(v, self.provider))
            except ScenarioError as exc:
                if not self.keep_going:
                    problems += [p for p in exc.problems if p not in problems]
                    continue
                scene = Scenario.of(v).scene
                token = scene.token if scene is not None else ""
                compiled.append(
                    VariantResult(
                        id=v.id,
                        label=v.label,
                        params=v.params,
                        token=token,
                        provenance=(),
                        warnings=(),
                        edited_agents={},
                        status=RunStatus.FAILED,
                        error=str(exc),
                    )
                )
        if problems:
            raise ScenarioError(problems)
        return variants, compiled

    def run(self, path: str | Path) -> RunResult:
        """The file's `RunResult` with the runner's one predictor (an error when it has several)."""
        return self._run_with_each(path, (self.predictor,))[0]

    def run_all(self, path: str | Path) -> tuple[RunResult, ...]:
        """One `RunResult` per predictor, in the runner's order; the file is compiled and re-simulated once."""
        return self._run_with_each(path, self.predictors)

    def _run_with_each(self, path: str | Path, predictors: tuple[Predictor, ...]) -> tuple[RunResult, ...]:
        path = Path(path)
        variants, compiled = self.compile(path)
        ready = [c for c in compiled if isinstance(c, CompiledVariant)]
        scenario = Scenario.of(variants[0])
        model_seed = self.seed if self.seed is not None else scenario.model_seed
        # SUMO replays in the re-simulation worker's process while the predictors run here; a thread
        # waits for it (the truths depend on the compiled variants only, never on a prediction).
        with ThreadPoolExecutor(1, thread_name_prefix="xhgp-resim") as waiting:
            truths = waiting.submit(self._ground_truths_by_variant, ready)
            return tuple(
                self._run_with(p, path, scenario, compiled, ready, truths, model_seed) for p in predictors
            )

    def _ground_truths_by_variant(self, ready: list[CompiledVariant]) -> dict[str, GroundTruth | None]:
        return dict(zip((c.variant.id for c in ready), self._ground_truths(ready), strict=True))

    def _run_with(
        self,
        predictor: Predictor,
        path: Path,
        scenario: Scenario,
        compiled: list,
        ready: list[CompiledVariant],
        truths: Future[dict[str, GroundTruth | None]],
        model_seed: int,
    ) -> RunResult:
        bases = {c.base.token: c for c in ready}  # one factual per distinct sample, first variant's view
        noise_seeds = tuple(model_seed + 1 + i for i in range(self.noise_seeds))
        graphs = {t: build_heterograph(c.base) for t, c in bases.items()}
        if Capability.TRUE_FUTURE in predictor.capabilities:
            paired = true_futures(
                {t: c.base for t, c in bases.items()},
                ready,
                truths.result(),
                model_seed,
                noise_seeds,
                keep_going=self.keep_going,
            )
        else:
            paired = predict_factual_and_variants(
                predictor,
                {t: c.base for t, c in bases.items()},
                ready,
                model_seed,
                noise_seeds,
                graphs,
                keep_going=self.keep_going,
            )
        failures = {ready[i].variant.id: message for i, message in paired.failures.items()}
        by_seed = [paired.factual, *paired.noise]
        samples, sides = [], {}
        for token, c in bases.items():
            sample, sides[token] = self._factual(
                c, by_seed[0][token], [p[token] for p in by_seed[1:]], noise_seeds
            )
            samples.append(sample)
        info = info_of(predictor)
        truth_of = truths.result()
        results, cf = [], iter(paired.variants)
        for c in compiled:
            if isinstance(c, VariantResult):
                results.append(c)
            else:
                results.append(
                    self._variant(
                        c,
                        next(cf),
                        by_seed[0][c.base.token],
                        sides[c.base.token],
                        failures,
                        truth_of[c.variant.id],
                        info,
                    )
                )
        unavailable = ()
        if self.explain:
            if Capability.EXPLANATIONS in predictor.capabilities:
                results = self._explain(_unwrapped(predictor), compiled, results, graphs, model_seed)
            else:
                unavailable = (f"explanations (--explain {self.explain}): not available for this predictor",)
        inner = _unwrapped(predictor)
        checkpoint = str(inner.checkpoint) if isinstance(inner, XHGPPredictor) else ""
        per_prediction = getattr(predictor, "samples_per_prediction", None) or 1
        return RunResult(
            str(path),
            scenario.name if scenario.name is not None else path.stem,
            scenario.description,
            model_seed,
            per_prediction,
            checkpoint,
            info.identity if checkpoint else "",
            tuple(samples),
            tuple(results),
            info,
            unavailable,
        )

    def _factual(
        self,
        c: CompiledVariant,
        prediction: Prediction,
        noise_predictions: list[Prediction],
        noise_seeds: tuple[int, ...],
    ) -> tuple[SampleResult, tuple]:
        """A factual sample's summary and noise floor, and what its variants' expectations read of it."""
        scorer = self.scorer(c.dataset)
        summary = scored(c.base, prediction, scorer)
        noise = []
        for p in noise_predictions:
            other = scored(c.base, p, scorer)
            noise.append((Side(other, c.base), diff(summary, other, identical(prediction, p))))
        floor = NoiseFloor(noise_seeds, tuple(d for _, d in noise), noise_spread([d for _, d in noise]))
        return SampleResult(c.base.token, c.base.map_name, summary, floor), (
            Side(summary, c.base),
            tuple(noise),
        )

    def _ground_truths(self, ready: list[CompiledVariant]) -> list[GroundTruth | None]:
        """Each variant's true counterfactual future (None everywhere when re-simulation is off)."""
        if not self.resimulate:
            return [None] * len(ready)
        for c in ready:
            root = c.dataset.dataroot
            if root not in self._bundles:
                self._bundles[root] = open_bundle(root)
        return ground_truths(ready, self._bundles, self.resimulators)

    def close(self) -> None:
        """Stop the re-simulation workers (they also stop when the process exits)."""
        for r in self.resimulators.values():
            r.close()
        self.resimulators.clear()

    def _truth_result(
        self, c: CompiledVariant, truth: GroundTruth | None, factual: Prediction, prediction: Prediction
    ) -> GroundTruthResult | None:
        if truth is None:
            return None
        if truth.source == NONE or truth.future is None:
            return GroundTruthResult(truth)
        scorer = self.scorer(c.dataset)
        f = scorer.score(c.base, factual, truth.future, TRUTH_METRICS)
        cf = scorer.score(c.base, prediction, truth.future, TRUTH_METRICS)
        return GroundTruthResult(truth, f, cf)

    def _variant(
        self,
        c: CompiledVariant,
        prediction: Prediction | None,
        factual: Prediction,
        side: tuple,
        failures: dict[str, str],
        truth: GroundTruth | None,
        predictor: PredictorInfo,
    ) -> VariantResult:
        meta = {
            "id": c.variant.id,
            "label": c.variant.label,
            "params": c.variant.params,
            "token": c.base.token,
            "provenance": c.provenance,
            "warnings": tuple(str(w) for w in c.warnings),
            "edited_agents": c.edited_agents,
        }
        if prediction is None:
            return VariantResult(**meta, status=RunStatus.FAILED, error=failures[c.variant.id])
        f_side, noise = side
        summary = scored(c.scene, prediction, self.scorer(c.dataset))
        clear = agent_clearances(c.edited_agents, c.scene, f_side.summary, summary)
        d = diff(f_side.summary, summary, identical(factual, prediction), clear)
        truth_result = self._truth_result(c, truth, factual, prediction)
        ev = Evaluation(
            c.variant.source,
            c.variant.id,
            f_side,
            Side(summary, c.scene),
            d,
            noise,
            truth_result,
            predictor.name,
            frozenset(predictor.capabilities),
        )
        checks = tuple(evaluate(e, ev) for e in c.expectations)
        return VariantResult(
            **meta,
            status=RunStatus.OK,
            summary=summary,
            diff=d,
            expectations=checks,
            factual_scene=c.base,
            scene=c.scene,
            ground_truth=truth_result,
        )

    def _explain(
        self,
        predictor: XHGPPredictor,
        compiled: list[CompiledVariant | VariantResult],
        results: list[VariantResult],
        graphs: dict,
        seed: int,
    ) -> list[VariantResult]:
        """The results with the factual and counterfactual explanations of every predicted variant."""
        factual: dict[str, Explanation] = {}
        out = []
        for c, r in zip(compiled, results, strict=True):
            if r.status != RunStatus.OK or not isinstance(c, CompiledVariant):
                out.append(r)
                continue
            token = c.base.token
            try:
                if token not in factual:
                    frozen = FrozenSample.of(predictor.model, c.base, graphs[token], seed, predictor.samples)
                    factual[token] = explain_frozen(frozen, self.explain, self.explain_target, seed)
                graph = c.graph if c.graph is not None else build_heterograph(c.scene)
                frozen = FrozenSample.of(
                    predictor.model, c.scene, graph, seed, predictor.samples, stream=token
                )
                counterfactual = explain_frozen(frozen, self.explain, self.explain_target, seed)
            except ValueError as exc:  # a target the prediction does not have (e.g. mode:K of an empty mode)
                raise UserError(f"--explain-target {self.explain_target}: {exc}") from None
            out.append(replace(r, explanation=explanation_diff(factual[token], counterfactual)))
        return out


def _unwrapped(predictor: Predictor) -> Predictor:
    """The predictor inside a `CheckedPredictor` (itself otherwise)."""
    return getattr(predictor, "inner", predictor)


def run_file(
    path: str | Path, checkpoint: Path | None = None, predictors: list | None = None, **kwargs
) -> RunResult | tuple[RunResult, ...]:
    """Run one scenario file (the Python API, e.g. in a notebook). With `predictors` - SPECs
    (`"xhgp-town"`, `"physics:oracle"`, `"module:callable"`) or `Predictor` objects - one `RunResult` per
    predictor; else one `RunResult` with `checkpoint` (the shipped one by default). See `Runner` for the
    options."""
    samples, batch_size = kwargs.pop("samples", None), kwargs.pop("batch_size", 32)
    if predictors is None:
        return Runner.from_checkpoint(checkpoint, samples, batch_size, **kwargs).run(path)
    loaded = tuple(load_predictor(p, samples, batch_size) if isinstance(p, str) else p for p in predictors)
    runner = Runner(loaded, **kwargs)
    try:
        return runner.run_all(path)
    finally:
        runner.close()
