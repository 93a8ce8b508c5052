"""The runner's typed results: a summary per prediction, the factual-vs-counterfactual diff, expectation
results, one `VariantResult` per variant and the `RunResult` of a scenario file.

Arrays are numpy (shapes in the field comments); ids are stable ids (lane `token:piece`, agent instance
token or inserted id), never graph indices. `runner.single.report` turns these into the published JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from runner.explanations import ExplanationDiff
from runner.ground_truth import GroundTruth
from xhgp.data.scene import Scene
from xhgp.inference.predictor import PredictorInfo
from xhgp.metrics.prediction_measures import Traversals


@dataclass(frozen=True, eq=False)
class PredictionSummary:
    """What the runner reads off one prediction.

    modes [K, 12, 2] m agent frame; probabilities [K]; mode_speeds [K, 12] m/s; mean_speed [12] m/s
    (probability-weighted); manoeuvres: probability per manoeuvre; mode_manoeuvres [K]; accuracy: devkit
    metrics against the recorded future; traversals: route / end lane / lane / node distributions;
    start_policy: {start node: {option: p}}; attention: per layer {"type": {...}, "incoming": [...]};
    bc_loss: -log-likelihood of the Scene's recorded traversal; filled_lanes: the poses [P, 2] m agent frame
    of the lane nodes the model's lane rules added before reading the Scene (`fill_lane_gaps`), drawn dashed.
    """

    modes: np.ndarray
    probabilities: np.ndarray
    mode_speeds: np.ndarray
    mean_speed: np.ndarray
    manoeuvres: dict[str, float]
    mode_manoeuvres: tuple[str, ...]
    accuracy: dict[str, float]
    traversals: Traversals
    start_policy: dict[str, dict[str, float]]
    attention: list[dict]
    bc_loss: float
    filled_lanes: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class ModePair:
    """A counterfactual mode matched to a factual one (Hungarian assignment on ADE). Distances in metres."""

    factual: int
    counterfactual: int
    ade: float
    fde: float
    p_factual: float
    p_counterfactual: float

    @property
    def probability_change(self) -> float:
        """p_counterfactual - p_factual of the matched pair."""
        return self.p_counterfactual - self.p_factual


@dataclass(frozen=True, eq=False)
class AgentClearance:
    """Each mode's smallest distance (m) over the horizon to one inserted or moved agent's box (the agent
    moving at its current velocity). `factual` measures the factual modes against the agent as the edit
    left it: would the unedited prediction have driven through it?"""

    agent: str
    edit: str  # "inserted" or "moved"
    factual: np.ndarray  # [K]
    counterfactual: np.ndarray  # [K]


@dataclass(frozen=True, eq=False)
class Diff:
    """Counterfactual against factual (cf - factual where a change is signed).

    pairs: the K matched mode pairs; mass_moved: 0.5 sum |p_cf(match) - p_factual| over pairs;
    mean_speed_change [12] m/s; slower_modes [12]: matched pairs whose cf mode is slower at each step
    (by at least 0.5 m/s);
    manoeuvre_change: per manoeuvre; accuracy_change: per metric; route_tv / end_lane_tv: total-variation
    distance between the route / end-lane distributions; lane_changes: (lane token, factual, cf) visit
    probabilities, largest changes first; identical: every number of the two predictions equal.
    """

    pairs: tuple[ModePair, ...]
    mass_moved: float
    mean_speed_change: np.ndarray
    slower_modes: np.ndarray
    manoeuvre_change: dict[str, float]
    accuracy_change: dict[str, float]
    route_tv: float
    end_lane_tv: float
    lane_changes: tuple[tuple[str, float, float], ...]
    identical: bool
    clearance: tuple[AgentClearance, ...] = ()


class RunStatus(StrEnum):
    """Whether a variant (a study row) was compiled, predicted and scored ("ok") or not ("failed", with the
    message)."""

    OK = "ok"
    FAILED = "failed"


class ExpectationStatus(StrEnum):
    """The outcome of one expectation (the strings of the JSON report)."""

    PASSED = "passed"
    FAILED = "failed"
    KNOWN_FAILURE = "known failure"  # failed, declared with `known_failure`
    UNEXPECTEDLY_PASSED = "unexpectedly passed"  # declared a known failure, and it held
    ERROR = "error"  # could not be measured
    NOT_AVAILABLE = "not available"  # needs what the predictor cannot give: neither passed nor failed


def coerce_status(instance: object, name: str, kind: type[StrEnum]) -> None:
    """A frozen dataclass's status given as its string (a report read back, a store row) becomes the enum;
    an unknown string is a ValueError naming the field."""
    value = getattr(instance, name)
    if not isinstance(value, kind):
        try:
            object.__setattr__(instance, name, kind(value))
        except ValueError:
            raise ValueError(f"{name}: {value!r} is not one of {', '.join(map(str, kind))}") from None


@dataclass(frozen=True, kw_only=True)
class ExpectationResult:
    """One expectation of the file on one variant: status is "passed", "failed", "known failure" (failed,
    declared with `known_failure`), "unexpectedly passed" (declared known failure that held), "error"
    (could not be measured) or "not available" (it needs what the predictor cannot give: neither passed nor
    failed). measured / threshold are in SI units (or the quantity's own: a count, a
    probability); noise is the spread sampling alone gives the same quantity (None when not asked)."""

    name: str
    where: str  # file:line of the expectation
    status: ExpectationStatus
    description: str
    measured: float | None
    threshold: str
    noise: float | None = None
    message: str | None = None
    parts: tuple[ExpectationResult, ...] = ()

    def __post_init__(self) -> None:
        coerce_status(self, "status", ExpectationStatus)

    @property
    def counts_as_failure(self) -> bool:
        """Whether it fails its run: failed or error (a known failure does not)."""
        return self.status in (ExpectationStatus.FAILED, ExpectationStatus.ERROR)


@dataclass(frozen=True, eq=False, kw_only=True)
class VariantResult:
    """One variant of a file: what was edited, the counterfactual summary, the diff and the expectations;
    or, when the variant could not be compiled or predicted, status "failed" with the message."""

    id: str
    label: str
    params: dict
    token: str  # the factual sample it edits
    provenance: tuple[str, ...]
    warnings: tuple[str, ...]
    edited_agents: dict[str, str]  # id -> "inserted" | "moved"
    status: RunStatus
    error: str | None = None
    summary: PredictionSummary | None = None
    diff: Diff | None = None
    expectations: tuple[ExpectationResult, ...] = ()
    factual_scene: Scene | None = None  # the Scenes it was predicted on (not in the JSON report)
    scene: Scene | None = None
    explanation: ExplanationDiff | None = None  # with `cf run --explain`
    ground_truth: GroundTruthResult | None = None  # the true counterfactual future, where there is one

    def __post_init__(self) -> None:
        coerce_status(self, "status", RunStatus)


@dataclass(frozen=True, eq=False)
class GroundTruthResult:
    """The counterfactual's true future (runner.ground_truth) and both predictions scored against it with
    the devkit's metrics (minADE_k, MissRate_k, minFDE_1; empty when there is no true future)."""

    truth: GroundTruth
    factual_accuracy: dict[str, float] = field(default_factory=dict)
    counterfactual_accuracy: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class NoiseFloor:
    """What sampling alone changes: the factual scene predicted at `seeds` besides the run seed, each
    diffed against the run seed's factual prediction; `diffs` are those diffs, `spread` the largest
    absolute value of each scalar (per step for per-step quantities)."""

    seeds: tuple[int, ...]
    diffs: tuple[Diff, ...]
    spread: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SampleResult:
    """One factual sample of a file (a file names one, or sweeps over several): its map, its prediction at
    the run seed, and the noise floor of that prediction."""

    token: str
    map_name: str
    factual: PredictionSummary
    noise: NoiseFloor


@dataclass(frozen=True, eq=False)
class RunResult:
    """A scenario file run by one predictor: each factual sample with its noise floor, and every variant."""

    file: str
    name: str
    description: str
    model_seed: int
    samples_per_prediction: int
    checkpoint: str
    checkpoint_digest: str
    samples: tuple[SampleResult, ...]
    variants: tuple[VariantResult, ...]
    predictor: PredictorInfo  # what made the predictions (checkpoint and digest: XHGP only)
    not_available: tuple[str, ...] = ()  # report sections this predictor cannot give (e.g. explanations)

    def sample(self, token: str) -> SampleResult:
        """The sample of prediction token `token` (one of this run's)."""
        return next(s for s in self.samples if s.token == token)

    @property
    def expectations(self) -> list[ExpectationResult]:
        """Every variant's expectation results, in variant order."""
        return [e for v in self.variants for e in v.expectations]

    @property
    def passed(self) -> bool:
        """No failed expectation and no failed variant (declared known failures do not count)."""
        return all(v.status == RunStatus.OK for v in self.variants) and not any(
            e.counts_as_failure for e in self.expectations
        )
