"""Reports of a `RunResult`: the JSON report (published schema `runner/schema/run-report-2.schema.json`; version 1,
without the predictor, stays next to it),
a Markdown summary, and the short terminal summary.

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
    RunStatus,
    VariantResult,
)
from xhgp.constants import FUTURE_FRAMES, future_times
from xhgp.finite_json import strict_dumps, with_reasons

if TYPE_CHECKING:
    from runner.explanations import ExplanationDiff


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


def _through(distances: np.ndarray, probabilities: np.ndarray) -> float:
    return float(probabilities[distances < THROUGH_M].sum())


def diff_json(d: Diff, factual: PredictionSummary, counterfactual: PredictionSummary) -> dict:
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
                "through_factual": _rounded(_through(c.factual, factual.probabilities)),
                "through_counterfactual": _rounded(_through(c.counterfactual, counterfactual.probabilities)),
            }
            for c in d.clearance
        ],
        "attention": [
            {"type": {k: [_rounded(v), _rounded(lc["type"].get(k, 0.0))] for k, v in lf["type"].items()}}
            for lf, lc in zip(factual.attention, counterfactual.attention, strict=True)
        ],
    }


def expectation_json(e: ExpectationResult) -> dict:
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


def ground_truth_line(v: VariantResult, result: RunResult) -> str:
    """One line: the simulated future against the predicted change, or why there is no true future."""
    t = v.ground_truth.truth
    if t.future is None:
        return f"no true counterfactual future: {t.reason}"
    if t.source == "recorded":
        return f"true future: the recorded one ({t.reason})"
    f, s, g = result.sample(v.token).factual, v.summary, v.ground_truth
    ade = ", ".join(
        f"{k} {g.factual_accuracy[k]:.2f}->{g.counterfactual_accuracy[k]:.2f}"
        for k in ("minADE_5", "minADE_10", "minFDE_1")
    )
    return (
        f"simulated future ({t.reason}): speed at 6 s {t.recorded_speed[-1]:.2f} -> {t.speed[-1]:.2f} m/s "
        f"(predicted {f.mean_speed[-1]:.2f} -> {s.mean_speed[-1]:.2f}); manoeuvre {t.recorded_manoeuvre} -> "
        f"{t.manoeuvre} (predicted stop {f.manoeuvres['stop']:.2f} -> {s.manoeuvres['stop']:.2f}); "
        f"vs simulated future: {ade}"
    )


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
    return json.loads(SCHEMA_PATH.read_text())


def validate_report(report: dict) -> None:
    """Raise jsonschema.ValidationError if the report does not follow the published schema."""
    jsonschema.Draft202012Validator(report_schema()).validate(report)


# --- Markdown and terminal ---------------------------------------------------------------------------
def _speed_row(values: list[float]) -> str:
    return " | ".join(f"{v:.2f}" for v in values)


def _noise_of(result: RunResult, token: str) -> dict:
    return result.sample(token).noise.spread


def variant_lines(v: VariantResult, result: RunResult) -> list[str]:
    """A few plain lines per variant (shared by the terminal and Markdown summaries)."""
    if v.status != RunStatus.OK:
        return [f"FAILED: {v.error}"]
    d, s = v.diff, v.summary
    f = result.sample(v.token).factual
    noise = _noise_of(result, v.token)
    n_speed = noise.get("mean_speed_change", np.zeros(FUTURE_FRAMES))
    lines = []
    if d.identical:
        lines.append("identical to the factual prediction (every number equal)")
    lines.append(
        f"mean speed at 3 s / 6 s: {f.mean_speed[5]:.2f} -> {s.mean_speed[5]:.2f} / {f.mean_speed[11]:.2f} -> "
        f"{s.mean_speed[11]:.2f} m/s (noise +-{n_speed[5]:.2f} / +-{n_speed[11]:.2f})"
    )
    lines.append(
        f"probability mass moved {d.mass_moved:.3f} (noise {noise.get('mass_moved', 0):.3f}); route change "
        f"(TV) {d.route_tv:.3f} (noise {noise.get('route_tv', 0):.3f})"
    )
    man = ", ".join(f"{m} {f.manoeuvres[m]:.2f}->{s.manoeuvres[m]:.2f}" for m in f.manoeuvres)
    lines.append(f"manoeuvres: {man}")
    acc = ", ".join(
        f"{k} {f.accuracy[k]:.2f}->{s.accuracy[k]:.2f}" for k in ("minADE_5", "minADE_10", "MissRate_10")
    )
    lines.append(f"accuracy vs recorded future: {acc}")
    for c in d.clearance:
        lines.append(
            f"clearance to {c.edit} {c.agent[:16]}: closest mode {c.factual.min():.2f} -> {c.counterfactual.min():.2f} m; "
            f"probability through it {_through(c.factual, f.probabilities):.2f} -> "
            f"{_through(c.counterfactual, s.probabilities):.2f}"
        )
    if v.ground_truth is not None:
        lines.append(ground_truth_line(v, result))
    if v.explanation is not None:
        lines.append(explanation_line(v.explanation))
    return lines


def explanation_line(x: ExplanationDiff) -> str:
    """Which relations gained or lost importance, and the edges that changed most."""
    shares = ", ".join(
        f"{r} {d:+.2f}" for r, d in sorted(x.share_change().items(), key=lambda kv: -abs(kv[1]))
    )
    edges = "; ".join(f"{r} {s[:10]}->{d[:12]} {a:.2f}->{b:.2f}" for r, s, d, a, b in x.changes[:4])
    return f"explanation ({x.factual.method}, {x.factual.target}): share change {shares}; edges {edges or 'none changed'}"


def expectation_line(e: ExpectationResult) -> str:
    mark = {
        "passed": "PASS",
        "failed": "FAIL",
        "known failure": "XFAIL",
        "unexpectedly passed": "XPASS",
        "error": "ERROR",
        "not available": "N/A",
    }[e.status]
    measured = "" if e.measured is None else f" measured {e.measured:.4g}"
    noise = "" if e.noise is None else f" (noise {e.noise:.3g})"
    extra = f" - {e.message}" if e.message else ""
    return f"{mark} {e.where} {e.name}:{measured}{noise}{extra}"


def predictor_label(result: RunResult) -> str:
    return result.predictor.name


def text_summary(result: RunResult) -> str:
    out = [
        f"{result.file}: {result.name} - {len(result.variants)} variant(s), predictor {predictor_label(result)}, "
        f"seed {result.model_seed}, {'passed' if result.passed else 'FAILED'}"
    ]
    out += [f"  {n}" for n in result.not_available]
    for v in result.variants:
        edited = ", ".join(f"{k[:16]} ({e})" for k, e in v.edited_agents.items())
        out.append(f"  [{v.label}] {v.id}" + (f"  edited: {edited}" if edited else ""))
        out += [f"    {line}" for line in variant_lines(v, result)]
        out += [f"    {expectation_line(e)}" for e in v.expectations]
    counts = expectation_counts(result)
    out.append(
        "  expectations: " + ", ".join(f"{n} {s}" for s, n in counts.items() if n)
        if any(counts.values())
        else "  expectations: none"
    )
    return "\n".join(out) + "\n"


def _predictor_line(result: RunResult) -> str:
    if result.checkpoint:
        return f"- checkpoint: `{Path(result.checkpoint).name}` ({result.checkpoint_digest})"
    p = result.predictor
    return (
        f"- predictor: `{p.name}` ({p.kind}: {p.identity}; gives {', '.join(p.capabilities) or 'modes only'})"
    )


def markdown_summary(result: RunResult, figures: dict[str, str] | None = None) -> str:
    figures = figures or {}
    out = [
        f"# {result.name}",
        "",
        result.description or "",
        "",
        f"- file: `{result.file}`",
        _predictor_line(result),
        f"- model seed {result.model_seed}, {result.samples_per_prediction} sampled trajectories per prediction",
        f"- outcome: **{'passed' if result.passed else 'failed'}**",
        "",
    ]
    for s in result.samples:
        f = s.factual
        out += [
            f"## Factual sample `{s.token}` ({s.map_name})",
            "",
            "| step (s) | " + " | ".join(f"{t:g}" for t in future_times()) + " |",
            "|---|" + "---|" * FUTURE_FRAMES,
            f"| mean speed (m/s) | {_speed_row(f.mean_speed)} |",
            f"| noise floor (m/s) | {_speed_row(s.noise.spread.get('mean_speed_change', np.zeros(FUTURE_FRAMES)))} |",
            "",
            "Accuracy against the recorded future: "
            + ", ".join(f"{k} {v:.3f}" for k, v in f.accuracy.items()),
            "",
        ]
    for v in result.variants:
        out += [f"## Variant {v.label} (`{v.id}`)", ""]
        out += [f"- {p}" for p in v.provenance]
        out += [f"- warning: {w}" for w in v.warnings]
        out.append("")
        out += [f"- {line}" for line in variant_lines(v, result)]
        if v.id in figures:
            out += ["", f"![{v.label}]({figures[v.id]})"]
        if f"{v.id}.explanation" in figures:
            out += ["", f"![{v.label}, explanations]({figures[v.id + '.explanation']})"]
        if v.expectations:
            out += [
                "",
                "| expectation | status | measured | threshold | noise | where |",
                "|---|---|---|---|---|---|",
            ]
            for e in v.expectations:
                measured = "" if e.measured is None else f"{e.measured:.4g}"
                noise = "" if e.noise is None else f"{e.noise:.3g}"
                out.append(f"| {e.name} | {e.status} | {measured} | {e.threshold} | {noise} | {e.where} |")
        out.append("")
    out += ["## Notes", ""] + [f"- {n}" for n in NOTES]
    return "\n".join(out) + "\n"
