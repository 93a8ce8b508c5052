"""The JSON report of a `RunResult` (published schema `runner/schema/run-report-2.schema.json`; version 1,
without the predictor, stays next to it) and its validation; its Markdown and terminal text are in
`report_text`.

The JSON holds no path of this machine and no time, so the same scenario gives the same report on any
machine and in any process (floats rounded to 6 decimals); golden files are these reports.
"""

from __future__ import annotations

import json
from collections import Counter
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import jsonschema
import numpy as np

from runner.results import (
    Diff,
    ExpectationResult,
    ExpectationStatus,
    PredictionSummary,
    RunResult,
    VariantResult,
)
from xhgp.finite_json import strict_dumps, with_reasons

if TYPE_CHECKING:
    pass

REPORT_VERSION = 2


SCHEMA_PATH = Path(__file__).resolve().parents[1] / "schema" / f"run-report-{REPORT_VERSION}.schema.json"


TOP_ROUTES = 8


TOP_EDGES = 6


THROUGH_M = 0.5  # a mode closer than this to an agent's box drives through it


NOTES = (
    "Accuracy (minADE, miss rate, minFDE, off-road rate) is measured against the recorded future of the factual "
    "scene with nuscenes-devkit's metrics; an edit can make that future no longer the right answer.",
    "Factual and counterfactual are predicted with the same per-sample random stream (run seed, sample token); "
    "the noise floor is the largest change the factual prediction shows at the noise seeds.",
    f"Clearance: each mode's smallest distance to an agent's box over 6 s, the agent moving at its current velocity; "
    f"'through' is the probability of modes closer than {THROUGH_M} m.",
)


STATUSES = tuple(ExpectationStatus)  # the order of the report's counts


def _rounded(x: float) -> float:
    return round(float(x), 6)


def _rounded_list(a: np.ndarray, decimals: int = 6):
    return np.round(np.asarray(a, dtype=float), decimals).tolist()


def summary_json(s: PredictionSummary) -> dict:
    """The JSON of one prediction summary (modes, probabilities, speeds, manoeuvres, accuracy, routes,
    policy, attention), rounded."""
    t = s.traversals
    return {
        "modes": _rounded_list(s.modes, 3),
        "probabilities": _rounded_list(s.probabilities),
        "mode_speeds": _rounded_list(s.mode_speeds, 3),
        "mode_manoeuvres": list(s.mode_manoeuvres),
        "mean_speed": _rounded_list(s.mean_speed),
        "manoeuvres": {k: _rounded(v) for k, v in s.manoeuvres.items()},
        "accuracy": {k: _rounded(v) for k, v in s.accuracy.items()},
        "bc_loss": None if np.isnan(s.bc_loss) else _rounded(s.bc_loss),
        "routes": [
            {"lanes": list(r), "probability": _rounded(p)} for r, p in list(t.routes.items())[:TOP_ROUTES]
        ],
        "route_count": len(t.routes),
        "end_lanes": {k: _rounded(v) for k, v in t.end_lanes.items()},
        "lane_visits": {k: _rounded(v) for k, v in t.lane_visits.items()},
        "node_visits": {k: _rounded(v) for k, v in t.node_visits.items()},
        "start_policy": {k: {o: _rounded(p) for o, p in v.items()} for k, v in s.start_policy.items()},
        "attention": [
            {
                "type": {k: _rounded(v) for k, v in layer["type"].items()},
                "incoming": [
                    {**e, "weight": _rounded(e["weight"]), "importance": _rounded(e["importance"])}
                    for e in layer["incoming"][:TOP_EDGES]
                ],
            }
            for layer in s.attention
        ],
    }


def through_probability(distances: np.ndarray, probabilities: np.ndarray) -> float:
    """Probability of the modes whose smallest distance (m, [K]) to an agent's box is under THROUGH_M."""
    return float(probabilities[distances < THROUGH_M].sum())


def diff_json(d: Diff, factual: PredictionSummary, counterfactual: PredictionSummary) -> dict:
    """The JSON of a factual-counterfactual diff: matched modes, distances, probability changes."""
    return {
        "identical": d.identical,
        "modes": [
            {
                "factual": p.factual,
                "counterfactual": p.counterfactual,
                "ade": _rounded(p.ade),
                "fde": _rounded(p.fde),
                "p_factual": _rounded(p.p_factual),
                "p_counterfactual": _rounded(p.p_counterfactual),
                "dp": _rounded(p.probability_change),
            }
            for p in d.pairs
        ],
        "mass_moved": _rounded(d.mass_moved),
        "mean_speed_change": _rounded_list(d.mean_speed_change),
        "slower_modes": [int(v) for v in d.slower_modes],
        "manoeuvre_change": {k: _rounded(v) for k, v in d.manoeuvre_change.items()},
        "accuracy_change": {k: _rounded(v) for k, v in d.accuracy_change.items()},
        "route_change": _rounded(d.route_tv),
        "end_lane_change": _rounded(d.end_lane_tv),
        "lane_changes": [
            {"lane": t, "factual": _rounded(f), "counterfactual": _rounded(c)} for t, f, c in d.lane_changes
        ],
        "clearance": [
            {
                "agent": c.agent,
                "edit": c.edit,
                "factual": _rounded_list(c.factual, 3),
                "counterfactual": _rounded_list(c.counterfactual, 3),
                "factual_min": _rounded(c.factual.min()),
                "counterfactual_min": _rounded(c.counterfactual.min()),
                "through_factual": _rounded(through_probability(c.factual, factual.probabilities)),
                "through_counterfactual": _rounded(
                    through_probability(c.counterfactual, counterfactual.probabilities)
                ),
            }
            for c in d.clearance
        ],
        "attention": [
            {"type": {k: [_rounded(v), _rounded(lc["type"].get(k, 0.0))] for k, v in lf["type"].items()}}
            for lf, lc in zip(factual.attention, counterfactual.attention, strict=True)
        ],
    }


def expectation_json(e: ExpectationResult) -> dict:
    """The JSON of one expectation's outcome, its place as `file:line`."""
    file, _, line = e.where.rpartition(":")
    out = {
        "name": e.name,
        "where": f"{Path(file).name}:{line}",
        "status": e.status,
        "description": e.description,
        "measured": None if e.measured is None else _rounded(e.measured),
        "threshold": e.threshold,
        "noise": None if e.noise is None else _rounded(e.noise),
        "message": e.message,
    }
    if e.parts:
        out["parts"] = [expectation_json(p) for p in e.parts]
    return out


def variant_json(v: VariantResult, result: RunResult) -> dict:
    """The JSON of one variant of `result`: edits, summaries, diff, accuracy, clearances and expectations."""
    out = {
        "id": v.id,
        "label": v.label,
        "params": v.params,
        "token": v.token,
        "status": v.status,
        "error": v.error,
        "provenance": list(v.provenance),
        "warnings": list(v.warnings),
        "edited_agents": dict(v.edited_agents),
        "expectations": [expectation_json(e) for e in v.expectations],
    }
    if v.summary is not None and v.diff is not None:
        factual = result.sample(v.token).factual
        out["counterfactual"] = summary_json(v.summary)
        out["diff"] = diff_json(v.diff, factual, v.summary)
    if v.explanation is not None:
        out["explanation"] = v.explanation.to_dict()
    if v.ground_truth is not None:
        out["ground_truth"] = ground_truth_json(v, result)
    return out


def ground_truth_json(v: VariantResult, result: RunResult) -> dict:
    """The true counterfactual future and the predicted change next to the true one."""
    g, t = v.ground_truth, v.ground_truth.truth
    out = {
        "source": t.source,
        "reason": t.reason,
        "recorded_speed": _rounded_list(t.recorded_speed),
        "recorded_manoeuvre": t.recorded_manoeuvre,
        "recorded_end_lane": t.recorded_end_lane,
        "future": None,
        "speed": None,
        "manoeuvre": None,
        "end_lane": None,
        "true_speed_change": None,
        "factual_accuracy": {k: _rounded(x) for k, x in g.factual_accuracy.items()},
        "counterfactual_accuracy": {k: _rounded(x) for k, x in g.counterfactual_accuracy.items()},
        "end_lane_probability": None,
    }
    if t.future is None:
        return out
    f = result.sample(v.token).factual
    out.update(
        future=_rounded_list(t.future),
        speed=_rounded_list(t.speed),
        manoeuvre=t.manoeuvre,
        end_lane=t.end_lane,
        true_speed_change=_rounded_list(t.speed - t.recorded_speed),
    )
    if v.summary is not None and t.end_lane is not None:
        out["end_lane_probability"] = {
            "factual": _rounded(f.traversals.end_lanes.get(t.end_lane, 0.0)),
            "counterfactual": _rounded(v.summary.traversals.end_lanes.get(t.end_lane, 0.0)),
        }
    return out


def _noise_json(spread: dict) -> dict:
    out = {}
    for k, v in spread.items():
        if isinstance(v, dict):
            out[k] = {a: _rounded(b) for a, b in v.items()}
        elif isinstance(v, np.ndarray):
            out[k] = _rounded_list(v)
        else:
            out[k] = _rounded(v)
    return out


def expectation_counts(result: RunResult) -> dict[str, int]:
    """{status: count} over every expectation of the run, every status present."""
    counts = Counter(e.status for e in result.expectations)
    return {s: counts.get(s, 0) for s in STATUSES}


def report_json(result: RunResult) -> dict:
    """The JSON report (plain types, sorted keys when written)."""
    return {
        "report": "xhgp-cf-run",
        "version": REPORT_VERSION,
        "file": Path(result.file).name,
        "name": result.name,
        "description": result.description,
        "checkpoint": {"name": Path(result.checkpoint).name, "digest": result.checkpoint_digest}
        if result.checkpoint
        else None,
        "predictor": _predictor_json(result),
        "not_available": list(result.not_available),
        "model_seed": result.model_seed,
        "samples_per_prediction": result.samples_per_prediction,
        "outcome": "passed" if result.passed else "failed",
        "expectation_counts": expectation_counts(result),
        "notes": list(NOTES),
        "samples": [
            {
                "token": s.token,
                "map": s.map_name,
                "factual": summary_json(s.factual),
                "noise_floor": {"seeds": list(s.noise.seeds), **_noise_json(s.noise.spread)},
            }
            for s in result.samples
        ],
        "variants": [variant_json(v, result) for v in result.variants],
    }


def _predictor_json(result: RunResult) -> dict:
    p = result.predictor
    return {"name": p.name, "kind": p.kind, "identity": p.identity, "capabilities": list(p.capabilities)}


def _is_flat(value: object) -> bool:
    """A list of numbers (or of lists of numbers): written on one line."""
    return isinstance(value, list) and all(
        isinstance(v, (int, float, type(None)))
        or (
            isinstance(v, list)
            and _is_flat(v)
            and not any(isinstance(w, list) and any(isinstance(x, list) for x in w) for w in v)
        )
        for v in value
    )


def _dump(value: object, indent: int) -> str:
    pad = " " * indent
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [
            f"{pad} {json.dumps(k, ensure_ascii=False)}: {_dump(value[k], indent + 1)}" for k in sorted(value)
        ]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    if isinstance(value, list) and value and not _is_flat(value):
        return "[\n" + ",\n".join(f"{pad} {_dump(v, indent + 1)}" for v in value) + f"\n{pad}]"
    return strict_dumps(value, ensure_ascii=False, separators=(", ", ": "))


def dumps(report: dict) -> str:
    """JSON with sorted keys, one key per line and lists of numbers on one line (readable diffs, small files);
    a NaN or infinity is written as null and listed under `non_finite` (JSON holds neither)."""
    return _dump(with_reasons(report), 0) + "\n"


@cache
def report_schema() -> dict:
    """The published run-report JSON schema (runner/schema/), read once."""
    return json.loads(SCHEMA_PATH.read_text())


def validate_report(report: dict) -> None:
    """Raise jsonschema.ValidationError if the report does not follow the published schema."""
    jsonschema.Draft202012Validator(report_schema()).validate(report)
