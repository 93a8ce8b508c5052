"""Evaluating a file's expectations (`dsl.expectations`) on one variant's factual and counterfactual results.

Each expectation reads one quantity of the factual or the counterfactual prediction (or their change, or
relative change), or a quantity comparing the two (mass moved, route change, slower modes, identical);
compares it with its threshold; and reports the spread the same quantity shows between the factual
prediction and the factual scene predicted at the noise seeds, so that an effect can be told from sampling.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dsl.context import EditContext, EditFailed
from dsl.expectations import QUANTITIES, Expectation
from dsl.placement import frame_to_focal
from dsl.selectors import select
from dsl.units import quantity
from runner.results import Diff, ExpectationResult, ExpectationStatus, GroundTruthResult, PredictionSummary
from xhgp.constants import FRAME_S
from xhgp.data.scene import Scene
from xhgp.inference.predictor import Capability
from xhgp.metrics.prediction_measures import clearance, speed_change_sign
from xhgp.yaml_source import Source

# What a quantity reads beyond modes and probabilities; a predictor without it gets "not available".
QUANTITY_NEEDS: dict[str, tuple[Capability, ...]] = {
    "route_probability": (Capability.TRAVERSALS,),
    "route_change": (Capability.TRAVERSALS,),
}


class NotMeasurable(Exception):
    """The expectation cannot be evaluated on this variant (its message says why)."""


@dataclass(frozen=True, eq=False)
class Side:
    """One prediction as expectations see it: its summary, and the Scene it was made on."""

    summary: PredictionSummary
    scene: Scene


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Everything a variant's expectations may read."""

    source: Source
    variant_id: str
    factual: Side
    counterfactual: Side
    diff: Diff
    noise: tuple[tuple[Side, Diff], ...]  # (factual at a noise seed, its diff against the run seed's factual)
    ground_truth: GroundTruthResult | None = None  # the true counterfactual future, where there is one
    predictor: str = ""  # the predictor's name (a known failure may be declared for some predictors only)
    capabilities: frozenset[Capability] = frozenset(Capability)  # what its predictions carry


def evaluate(expectation: Expectation, ev: Evaluation) -> ExpectationResult:
    """The result of one (possibly combined) expectation."""
    result = _evaluate(expectation, ev)
    declared_for = expectation.known_failure_for
    if expectation.known_failure and (not declared_for or ev.predictor in declared_for):
        if result.status == ExpectationStatus.FAILED:
            return _with(result, status=ExpectationStatus.KNOWN_FAILURE, message=expectation.known_failure)
        if result.status == ExpectationStatus.PASSED:
            return _with(
                result,
                status=ExpectationStatus.UNEXPECTEDLY_PASSED,
                message=f"declared a known failure ({expectation.known_failure}) but it held",
            )
    return result


def _with(result: ExpectationResult, **changes) -> ExpectationResult:
    return ExpectationResult(**{**result.__dict__, **changes})


def _evaluate(e: Expectation, ev: Evaluation) -> ExpectationResult:
    if e.combine:
        parts = tuple(_evaluate(p, ev) for p in e.parts)
        available = [p for p in parts if p.status != ExpectationStatus.NOT_AVAILABLE]
        decided = (
            any(p.status == ExpectationStatus.PASSED for p in available)
            if e.combine == "any"
            else any(p.status != ExpectationStatus.PASSED for p in available)
        )  # a passing part decides `any`, a failing one `all`, whatever the parts not available say
        if any(p.status == ExpectationStatus.ERROR for p in parts):
            status = ExpectationStatus.ERROR
        elif len(available) < len(parts) and not decided:
            status = ExpectationStatus.NOT_AVAILABLE
        else:
            holds = [p.status == ExpectationStatus.PASSED for p in available]
            status = _passed_or_failed(any(holds) if e.combine == "any" else all(holds))
        return _result(e, status, threshold=e.combine, parts=parts)
    missing = [c.value for c in QUANTITY_NEEDS.get(e.quantity, ()) if c not in ev.capabilities]
    if missing:
        return _result(
            e,
            ExpectationStatus.NOT_AVAILABLE,
            message=f"needs {', '.join(missing)}, which predictor {ev.predictor} does not give",
        )
    try:
        measured, noise = _measure(e, ev)
    except NotMeasurable as exc:
        return _result(e, ExpectationStatus.ERROR, message=str(exc))
    holds = _compare(e, measured)
    if e.beyond_noise is not None:
        beyond = abs(measured) > noise
        holds = holds and (beyond if e.beyond_noise else not beyond)
    return _result(e, _passed_or_failed(holds), measured=measured, noise=noise)


def _result(
    e: Expectation,
    status: ExpectationStatus,
    measured: float | None = None,
    threshold: str | None = None,
    **rest,
) -> ExpectationResult:
    """The result of `e` with its own name, place, description and threshold (`threshold`: a combined
    expectation's "any" / "all"); `rest`: noise, message, parts."""
    return ExpectationResult(
        name=e.name,
        where=e.where,
        status=status,
        description=e.describe(),
        measured=measured,
        threshold=e.threshold_text if threshold is None else threshold,
        **rest,
    )


def _passed_or_failed(holds: bool) -> ExpectationStatus:
    return ExpectationStatus.PASSED if holds else ExpectationStatus.FAILED


def _compare(e: Expectation, value: float) -> bool:
    if e.comparison is None:  # identical_to_factual
        return bool(value)
    name, threshold = e.comparison
    if name == "below":
        return value < threshold
    if name == "above":
        return value > threshold
    if name == "at_most":
        return value <= threshold
    if name == "at_least":
        return value >= threshold
    low, high = threshold
    return low <= value <= high


def _measure(e: Expectation, ev: Evaluation) -> tuple[float, float]:
    """(the measured value, the noise floor of the same value)."""
    spec = QUANTITIES[e.quantity]
    if spec.pairwise:
        value = _pairwise(e, ev.diff, ev)
        if e.quantity == "speed_change_agrees_with_simulation":
            return value, 0.0  # a sign against the world: sampling noise has no counterpart
        noise = max((abs(_pairwise(e, d, ev)) for _, d in ev.noise), default=0.0)
        return value, noise
    f, c = _single(e, ev.factual, ev), _single(e, ev.counterfactual, ev)
    noise_values = [_single(e, side, ev) for side, _ in ev.noise]
    if e.of == "factual":
        return f, max((abs(v - f) for v in noise_values), default=0.0)
    if e.of == "counterfactual":
        return c, max((abs(v - f) for v in noise_values), default=0.0)
    if e.of == "change":
        return c - f, max((abs(v - f) for v in noise_values), default=0.0)
    if f == 0:
        raise NotMeasurable("the relative change of a quantity whose factual value is 0 is undefined")
    return (c - f) / abs(f), max((abs(v - f) / abs(f) for v in noise_values), default=0.0)


def _step(e: Expectation) -> int:
    return round(e.args["at"] / FRAME_S) - 1


def _simulated(ev: Evaluation):
    """The simulated ground truth, or NotMeasurable saying why there is none."""
    gt = ev.ground_truth
    if gt is None:
        raise NotMeasurable("re-simulation is off (--no-resim)")
    if gt.truth.source != "simulated":
        raise NotMeasurable(f"no simulated future: {gt.truth.reason}")
    return gt.truth


def _sign_agrees(e: Expectation, d: Diff, ev: Evaluation) -> float:
    truth = _simulated(ev)
    step = _step(e)
    change = truth.speed[step] - truth.recorded_speed[step]
    return float(speed_change_sign(d.mean_speed_change[step]) == speed_change_sign(change))


# One measure per pairwise quantity (dsl.expectations.QUANTITIES with pairwise=True): (e, diff, ev) -> value.
PAIRWISE_MEASURES: dict[str, Callable[[Expectation, Diff, Evaluation], float]] = {
    "speed_change_agrees_with_simulation": _sign_agrees,
    "slower_modes": lambda e, d, ev: float(d.slower_modes[_step(e)]),
    "mass_moved": lambda e, d, ev: d.mass_moved,
    "route_change": lambda e, d, ev: d.route_tv,
    "identical_to_factual": lambda e, d, ev: float(d.identical),
}


def _pairwise(e: Expectation, d: Diff, ev: Evaluation) -> float:
    return PAIRWISE_MEASURES[e.quantity](e, d, ev)


ACCURACY_QUANTITIES = ("min_ade", "miss_rate", "min_fde", "off_road_rate")  # read off the devkit's accuracy


def _simulated_min_ade(e: Expectation, s: PredictionSummary, ev: Evaluation) -> float:
    truth = _simulated(ev)
    order = np.argsort(-s.probabilities, kind="stable")[: int(e.args["k"])]
    return float(np.linalg.norm(s.modes[order] - truth.future[None], axis=-1).mean(-1).min())


def _accuracy(e: Expectation, s: PredictionSummary, ev: Evaluation) -> float:
    return s.accuracy[QUANTITIES[e.quantity].measure.format(k=int(e.args.get("k", 1)))]


def _manoeuvre_probability(e: Expectation, s: PredictionSummary, ev: Evaluation) -> float:
    m = e.args["manoeuvre"]
    return s.manoeuvres["left"] + s.manoeuvres["right"] if m == "turn" else s.manoeuvres[m]


def _route_probability(e: Expectation, s: PredictionSummary, ev: Evaluation) -> float:
    lanes = selected_lanes(e, ev)
    ending = bool(e.args.get("ending", False))
    return float(
        sum(
            p
            for route, p in s.traversals.routes.items()
            if (route[-1] in lanes if ending else lanes & set(route))
        )
    )


def _clearance(e: Expectation, s: PredictionSummary, ev: Evaluation) -> float:
    agents = _selected_agents(e, ev)
    keep = s.probabilities >= e.args.get("min_probability", 0.0)
    if not keep.any():
        raise NotMeasurable("no mode is as probable as min_probability")
    return float(min(clearance(s.modes[keep], a).min() for a in agents))


# One measure per quantity of one prediction (the others of dsl.expectations.QUANTITIES): (e, summary, ev).
SINGLE_MEASURES: dict[str, Callable[[Expectation, PredictionSummary, Evaluation], float]] = {
    "simulated_min_ade": _simulated_min_ade,
    "mean_speed": lambda e, s, ev: float(s.mean_speed[_step(e)]),
    **dict.fromkeys(ACCURACY_QUANTITIES, _accuracy),
    "manoeuvre_probability": _manoeuvre_probability,
    "route_probability": _route_probability,
    "clearance": _clearance,
}


def _single(e: Expectation, side: Side, ev: Evaluation) -> float:
    measure = SINGLE_MEASURES.get(e.quantity)
    if measure is None:
        raise NotMeasurable(f"unknown quantity {e.quantity!r}")
    return measure(e, side.summary, ev)


def _context(e: Expectation, ev: Evaluation) -> EditContext:
    return EditContext(ev.source, e.path, 0, ev.variant_id)


def _problem_text(ctx: EditContext) -> str:
    return (
        "; ".join(f"{p.message}" + (f" ({p.found})" if p.found else "") for p in ctx.problems)
        or "cannot resolve"
    )


def _selected_agents(e: Expectation, ev: Evaluation) -> list:
    ctx = _context(e, ev)
    try:
        return select(ev.counterfactual.scene, e.args["agents"], ctx, ("agents",), allow_focal=False)
    except EditFailed:
        raise NotMeasurable(f"agents: {_problem_text(ctx)}") from None


def selected_lanes(e: Expectation, ev: Evaluation) -> set[str]:
    """Lane-record tokens chosen by the expectation's `lanes:` (every given predicate must hold)."""
    spec = e.args["lanes"]
    scene = ev.factual.scene
    records = {n.source_token for n in scene.lanes} | {n.source_token for n in ev.counterfactual.scene.lanes}
    chosen = set(records)
    if "tokens" in spec:
        picked = set()
        for ref in spec["tokens"]:
            token = ref.rsplit(":", 1)[0] if ":" in ref else ref
            matches = [r for r in records if r == token] or [r for r in records if r.startswith(token)]
            if len(matches) != 1:
                raise NotMeasurable(f"lanes.tokens: {ref!r} matches {len(matches)} lanes of the scene")
            picked.add(matches[0])
        chosen &= picked
    path = [scene.lanes[i].source_token for i in scene.traversal.node_sequence]
    if spec.get("on_focal_path") or spec.get("last_on_focal_path"):
        if not path:
            raise NotMeasurable("the focal agent's recorded path is on no lane node")
        chosen &= set(path) if spec.get("on_focal_path") else {path[-1]}
    if "near" in spec:
        near = spec["near"]
        ctx = _context(e, ev)
        try:
            xy = np.array([quantity(near["x"], "length"), quantity(near["y"], "length")])
            xy, _ = frame_to_focal(
                scene, near.get("frame", "focal"), xy, 0.0, ctx, ("lanes", "near", "frame")
            )
        except EditFailed:
            raise NotMeasurable(f"lanes.near: {_problem_text(ctx)}") from None
        radius = quantity(near["distance"], "length")
        close = {n.source_token for n in scene.lanes if np.min(np.hypot(*(n.poses[:, :2] - xy).T)) <= radius}
        chosen &= close
    if not chosen:
        raise NotMeasurable("lanes: the selector chooses no lane of the scene")
    return chosen
