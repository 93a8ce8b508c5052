"""Counterfactual faithfulness (`xhgp cf faithfulness STUDY_FILE`): does a predictor change its prediction the
way traffic really changes when the world is edited?

A study file (docs/studies.md) names the samples and the scenarios; each scenario's world edits are applied
to every sample where they compile (a selector that finds no leading vehicle leaves the sample out: the
edit is not meaningful there), the town is re-simulated with them (one replay for all samples), and each
predictor is scored on the pairs that got a simulated future:

- corr: Pearson correlation, over samples, of the predicted change of mean speed at 3 s and 6 s
  (counterfactual minus factual prediction, probability-weighted) with the simulated change (simulated minus
  recorded future);
- sign: the share of samples where the two changes have the same sign (`speed_change_sign`: |change| under
  0.1 m/s counts as 0);
- minADE_k of the factual and of the counterfactual prediction against the simulated future (devkit metric);
- near_inserted: where the edit inserts an agent, the probability of the counterfactual modes that pass
  within NEAR_M (0.5 m) of its box at the same step (a stopped agent stays put, a moving one keeps its
  velocity: `xhgp.metrics.prediction_measures.clearance`), averaged over samples;
- false stops of the counterfactual prediction against the simulated future, on the samples whose simulated
  car drives faster than 5 m/s at 6 s (`xhgp.metrics.false_stops`): a model that slows everywhere fails here;
- no_effect_within_noise: of the samples whose simulated change of speed is within the sign dead band at 3 s
  and 6 s (the edit changed nothing for traffic), the share whose predicted change at 3 s and 6 s stays within
  the noise floor: the largest change the factual prediction shows at NOISE_SEEDS other run seeds;
- corr_6s_by_distance: where the edit inserts an agent, the correlation at 6 s within bins of the inserted
  agent's distance from the focal agent (DISTANCE_BINS_M), each with its sample count.

Any predictor can be scored (`--predictor`, docs/predictors.md); by default the checkpoint and the devkit's
physics baselines (`physics:cv`, `physics:oracle`), which read the focal agent's own history only, so a
world edit leaves their prediction unchanged: their predicted change is 0 (correlation undefined), the
floor any interaction-aware model must beat.
"""

from __future__ import annotations

import math
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from dsl.compiler import CompiledVariant, compile_on
from dsl.study_file import StudySpec, load_study
from runner.factual_and_variants import PairedPredictions, predict_factual_and_variants
from runner.ground_truth import SIMULATED, GroundTruth, ground_truths
from runner.number_text import number_text
from runner.studies.preflight import check_study
from runner.studies.study import select_samples
from xhgp.data.provider import SceneProvider
from xhgp.errors import UserError
from xhgp.finite_json import strict_dumps, with_reasons
from xhgp.inference import Prediction
from xhgp.inference.predictor import Predictor
from xhgp.inference.predictor_spec import check_distinct_names, load_predictor
from xhgp.metrics.accuracy import AccuracyScorer
from xhgp.metrics.false_stops import MOVING_MPS, false_stops
from xhgp.metrics.prediction_measures import clearance, mean_speed, speed_change_sign
from xhgp.model.checkpoint import resolve_checkpoint
from xhgp.problems import ScenarioError
from xhgp.resim.resimulate import Resimulator
from xhgp.synth.resim_bundle import ResimBundle, open_bundle

STEPS = {"3s": 5, "6s": 11}  # future step index of each reported time
NEAR_M = 0.5  # a mode this close to an inserted agent's box drives into it
DEFAULT_BASELINES = ("physics:cv", "physics:oracle")  # scored next to the checkpoint by default
ADE_METRICS = ("minADE_5", "minADE_10")  # what a pair reads of its accuracy against the simulated future
NOISE_SEEDS = 3  # other run seeds of each factual sample: the noise floor of its predicted change
DISTANCE_BINS_M = (
    (0.0, 20.0),
    (20.0, 35.0),
    (35.0, 60.0),
    (60.0, math.inf),
)  # inserted agent, from the focal


@dataclass(frozen=True)
class FaithfulnessRow:
    """One (scenario variant, predictor): how many samples took part and the scores (NaN where undefined)."""

    variant: str
    predictor: str
    applicable: int  # samples the edit compiled on
    simulated: int  # of those, samples with a simulated future
    corr_3s: float
    corr_6s: float
    sign_3s: float
    sign_6s: float
    true_change_6s: float  # mean simulated change of speed at 6 s, m/s
    predicted_change_6s: float
    min_ade_5_factual: float
    min_ade_5_counterfactual: float
    min_ade_10_factual: float
    min_ade_10_counterfactual: float
    no_ground_truth: dict  # {reason: samples}
    near_inserted: float = math.nan  # probability within NEAR_M of an inserted agent (NaN: none inserted)
    moving_samples: int = 0  # simulated car faster than MOVING_MPS at 6 s: the false-stop samples
    stop_probability: float = math.nan  # counterfactual modes slower than 1 m/s at 6 s (false_stops)
    top_mode_stops: float = math.nan
    top_speed_error: float = math.nan  # m/s, most likely counterfactual mode at 6 s - simulated
    no_effect_samples: int = 0  # simulated change within the sign dead band at 3 s and 6 s
    no_effect_within_noise: float = math.nan  # of those, predicted change within the noise floor
    corr_6s_by_distance: dict = field(default_factory=dict)  # {"20-35 m": [samples, corr]}


@dataclass
class _Pair:
    """One sample under one variant with its simulated future, and per predictor its scores against it."""

    truth: GroundTruth
    ade: dict  # {predictor: {(k, "factual"|"counterfactual"): minADE_k}}
    predicted_change: dict  # {predictor: [12] m/s}
    near: dict  # {predictor: probability of modes within NEAR_M of an inserted agent, NaN: none inserted}
    counterfactual: dict = field(default_factory=dict)  # {predictor: (modes [K, 12, 2], probabilities [K])}
    noise_floor: dict = field(default_factory=dict)  # {predictor: [12] m/s, largest |change| at noise seeds}
    inserted_distance: float = math.nan  # m, the nearest inserted agent's distance from the focal agent


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    if len(a) < 3 or np.std(a) < 1e-9 or np.std(b) < 1e-9:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])


def run_faithfulness(
    path: str | Path,
    checkpoint: Path | None = None,
    progress: bool = True,
    predictors: list[str] | None = None,
) -> list[FaithfulnessRow]:
    """Every (variant, predictor) row of a faithfulness study file. predictors: `--predictor` SPECs
    (docs/predictors.md); default: the checkpoint (`checkpoint`, else the file's, else the shipped one) and
    the devkit's physics baselines."""
    spec: StudySpec = load_study(path)
    provider = SceneProvider()
    check_study(spec, provider)
    dataset = provider.dataset(spec.dataroot, spec.version)
    bundle = open_bundle(dataset.nusc.dataroot)
    if bundle is None:
        raise UserError(
            f"{dataset.nusc.dataroot} has no re-simulation folder (xhgp-resim/): counterfactual "
            "faithfulness needs a town built by `xhgp synth`"
        )
    if not predictors:
        chosen = checkpoint or (
            Path(spec.checkpoint) if spec.checkpoint else None
        )  # --checkpoint over the file's
        predictors = [str(resolve_checkpoint(chosen)), *DEFAULT_BASELINES]
    loaded = [load_predictor(p, spec.samples_per_prediction) for p in predictors]
    check_distinct_names(loaded)
    scorer = AccuracyScorer(dataset.extractor.helper)
    tokens = select_samples(spec, provider)
    compiled: list[tuple[str, CompiledVariant]] = []
    applicable: Counter = Counter()
    for token in tqdm(tokens, desc="compile", disable=not progress):
        base = dataset.scene(token)
        for vid, variant in spec.variants:
            try:
                compiled.append((vid, compile_on(variant, base, dataset)))
            except ScenarioError:
                continue  # the edit does not apply to this sample (no leading vehicle, no room, ...)
            applicable[vid] += 1
    predicted, truths = _predict_beside_resimulation(
        loaded, [c for _, c in compiled], spec.model_seed, bundle, progress
    )
    missing: dict[str, Counter] = {vid: Counter() for vid, _ in spec.variants}
    kept: list[tuple[str, CompiledVariant, GroundTruth]] = []
    kept_index: list[int] = []
    for i, ((vid, c), truth) in enumerate(zip(compiled, truths, strict=True)):
        if truth.source == SIMULATED:
            kept.append((vid, c, truth))
            kept_index.append(i)
        else:
            missing[vid][truth.reason] += 1
    kept_pairs = [_Pair(truth, {}, {}, {}) for _, _, truth in kept]  # filled per predictor below
    for predictor, paired in zip(loaded, predicted, strict=True):
        variants = [paired.variants[i] for i in kept_index]
        floors = {
            token: _noise_floor(f, [n[token] for n in paired.noise]) for token, f in paired.factual.items()
        }
        for (_, c, truth), pair, cf in zip(kept, kept_pairs, variants, strict=True):
            f = paired.factual[c.base.token]
            fa, ca = (scorer.score(c.base, p, truth.future, ADE_METRICS) for p in (f, cf))
            pair.ade[predictor.name] = {
                (k, side): acc[f"minADE_{k}"]
                for k in (5, 10)
                for side, acc in (("factual", fa), ("counterfactual", ca))
            }
            fm, fp = np.asarray(f.modes, float), np.asarray(f.probabilities, float)
            cm, cp = np.asarray(cf.modes, float), np.asarray(cf.probabilities, float)
            pair.predicted_change[predictor.name] = mean_speed(cm, cp) - mean_speed(fm, fp)
            inserted = [a for a in c.scene.agents if c.edited_agents.get(a.instance_token) == "inserted"]
            pair.near[predictor.name] = _near_probability(cm, cp, inserted)
            pair.counterfactual[predictor.name] = (cm, cp)
            pair.noise_floor[predictor.name] = floors[c.base.token]
            if inserted:
                pair.inserted_distance = min(float(np.linalg.norm(a.position)) for a in inserted)
    pairs = {
        vid: [p for (v, _, _), p in zip(kept, kept_pairs, strict=True) if v == vid]
        for vid, _ in spec.variants
    }
    return [
        _row(vid, p.name, applicable[vid], pairs[vid], dict(missing[vid]))
        for vid, _ in spec.variants
        for p in loaded
    ]


def _predict_beside_resimulation(
    loaded: list[Predictor], compiled: list[CompiledVariant], seed: int, bundle: ResimBundle, progress: bool
) -> tuple[list[PairedPredictions], list[GroundTruth]]:
    """(each predictor's PairedPredictions of every compiled variant and its factual sample, at the run seed
    and the noise seeds; every variant's ground truth). The re-simulation waits on its worker process in a
    thread while the predictors run here: a prediction does not depend on its ground truth, so every compiled
    variant is predicted and the caller drops those without one."""
    root = compiled[0].dataset.dataroot if compiled else ""
    with Resimulator(bundle) as resim, ThreadPoolExecutor(1) as beside:
        simulating = beside.submit(ground_truths, compiled, {root: bundle}, {root: resim}, progress=progress)
        bases = {c.base.token: c.base for c in compiled}
        noise_seeds = tuple(seed + 1 + i for i in range(NOISE_SEEDS))
        threads = torch.get_num_threads()
        # the re-simulation's branches hold the cores; torch's spinning thread pools would starve them
        torch.set_num_threads(1)
        try:
            predicted = [
                predict_factual_and_variants(
                    predictor, bases, compiled, seed, noise_seeds, chunk=32, progress=progress
                )
                for predictor in loaded
            ]
        except BaseException:
            resim.stop()  # the re-simulation beside ends after its current chunk, not after every query
            raise
        finally:
            torch.set_num_threads(threads)
        return predicted, simulating.result()


def _noise_floor(factual: Prediction, others: list[Prediction]) -> np.ndarray:
    """[12] m/s: the largest |change of mean speed| between a factual prediction and the same sample at other
    run seeds (0 without any: a deterministic predictor has no noise)."""
    base = mean_speed(np.asarray(factual.modes, float), np.asarray(factual.probabilities, float))
    changes = [
        np.abs(mean_speed(np.asarray(o.modes, float), np.asarray(o.probabilities, float)) - base)
        for o in others
    ]
    return np.max(changes, axis=0) if changes else np.zeros_like(base)


def _near_probability(modes: np.ndarray, probabilities: np.ndarray, agents: list) -> float:
    """Probability of the modes [K, 12, 2] passing within NEAR_M of any of `agents` (NaN without agents)."""
    if not agents:
        return math.nan
    gap = np.min([clearance(modes, a) for a in agents], axis=0)  # [K] metres
    return float(probabilities[gap < NEAR_M].sum())


def _row(vid: str, name: str, applicable: int, pairs: list[_Pair], missing: dict) -> FaithfulnessRow:
    if not pairs:
        nan = math.nan
        return FaithfulnessRow(
            vid, name, applicable, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, missing
        )
    true = np.stack([p.truth.speed - p.truth.recorded_speed for p in pairs])
    pred = np.stack([p.predicted_change[name] for p in pairs])
    scores = {}
    for label, step in STEPS.items():
        scores[f"corr_{label}"] = _corr(pred[:, step], true[:, step])
        scores[f"sign_{label}"] = float(
            np.mean(speed_change_sign(pred[:, step]) == speed_change_sign(true[:, step]))
        )
    mean = {key: float(np.mean([p.ade[name][key] for p in pairs])) for key in pairs[0].ade[name]}
    near = [p.near[name] for p in pairs if not math.isnan(p.near[name])]
    stops = false_stops(
        [p.counterfactual[name][0] for p in pairs],
        [p.counterfactual[name][1] for p in pairs],
        np.stack([p.truth.future for p in pairs]),
    )
    steps = list(STEPS.values())
    no_effect = np.all(speed_change_sign(true[:, steps]) == 0, axis=1)
    floor = np.stack([p.noise_floor[name] for p in pairs])
    within = np.all(np.abs(pred[:, steps]) <= floor[:, steps] + 1e-9, axis=1)
    distance = np.array([p.inserted_distance for p in pairs])
    by_distance = {}
    for low, high in DISTANCE_BINS_M:
        sel = (distance >= low) & (distance < high)
        if sel.any():
            label = f"{low:g}-{high:g} m" if math.isfinite(high) else f">= {low:g} m"
            by_distance[label] = [int(sel.sum()), _corr(pred[sel, STEPS["6s"]], true[sel, STEPS["6s"]])]
    return FaithfulnessRow(
        vid,
        name,
        applicable,
        len(pairs),
        scores["corr_3s"],
        scores["corr_6s"],
        scores["sign_3s"],
        scores["sign_6s"],
        float(true[:, 11].mean()),
        float(pred[:, 11].mean()),
        mean[(5, "factual")],
        mean[(5, "counterfactual")],
        mean[(10, "factual")],
        mean[(10, "counterfactual")],
        dict(missing),
        float(np.mean(near)) if near else math.nan,
        stops.samples,
        stops.stop_probability,
        stops.top_mode_stops,
        stops.top_speed_error,
        int(no_effect.sum()),
        float(within[no_effect].mean()) if no_effect.any() else math.nan,
        by_distance,
    )


def faithfulness_markdown(rows: list[FaithfulnessRow]) -> str:
    """The table, one row per (variant, predictor), and each variant's samples without a simulated future."""
    out = [
        "| variant | predictor | samples (simulated) | corr 3 s | corr 6 s | sign 3 s | sign 6 s | "
        "true / predicted change 6 s (m/s) | minADE_5 factual -> cf | minADE_10 factual -> cf | "
        f"p within {NEAR_M} m of the inserted agent |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r.variant} | {r.predictor} | {r.applicable} ({r.simulated}) | {number_text(r.corr_3s)} | {number_text(r.corr_6s)} | "
            f"{number_text(r.sign_3s)} | {number_text(r.sign_6s)} | {number_text(r.true_change_6s)} / {number_text(r.predicted_change_6s)} | "
            f"{number_text(r.min_ade_5_factual)} -> {number_text(r.min_ade_5_counterfactual)} | "
            f"{number_text(r.min_ade_10_factual)} -> {number_text(r.min_ade_10_counterfactual)} | {number_text(r.near_inserted)} |"
        )
    out += [
        "",
        f"Guards against a model that slows everywhere: false stops of the counterfactual prediction on the samples "
        f"whose simulated car drives faster than {MOVING_MPS:g} m/s at 6 s, and, where the simulated change is "
        f"nil, the share of predicted changes within the noise floor ({NOISE_SEEDS} other run seeds).",
        "",
        "| variant | predictor | moving samples | p on stopping | most likely mode stops | its speed error 6 s "
        "(m/s) | nil simulated change: samples, within noise | corr 6 s by inserted agent's distance |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        bins = "; ".join(f"{k}: {number_text(c)} ({n})" for k, (n, c) in r.corr_6s_by_distance.items()) or "-"
        out.append(
            f"| {r.variant} | {r.predictor} | {r.moving_samples} | {number_text(r.stop_probability, 3)} | "
            f"{number_text(r.top_mode_stops, 3)} | {number_text(r.top_speed_error)} | {r.no_effect_samples}, "
            f"{number_text(r.no_effect_within_noise)} | {bins} |"
        )
    notes = {r.variant: r.no_ground_truth for r in rows if r.no_ground_truth}
    for vid, reasons in notes.items():
        out.append("")
        out.append(
            f"{vid}: no simulated future for "
            + "; ".join(f"{n} sample(s): {why}" for why, n in reasons.items())
        )
    return "\n".join(out) + "\n"


def write_faithfulness(rows: list[FaithfulnessRow], out: Path) -> Path:
    """OUT/faithfulness.md and OUT/faithfulness.json; returns the Markdown file."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "faithfulness.json").write_text(
        strict_dumps([with_reasons(asdict(r)) for r in rows], indent=1) + "\n"
    )
    md = out / "faithfulness.md"
    md.write_text(faithfulness_markdown(rows))
    return md
