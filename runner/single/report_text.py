"""The text of a `RunResult`: the Markdown summary (report.md) and the short terminal summary, one line per
measure of each variant and expectation (its JSON report: `runner.single.report`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from runner.results import ExpectationResult, RunResult, RunStatus, VariantResult
from runner.single.report import NOTES, expectation_counts, through_probability
from xhgp.constants import FUTURE_FRAMES, future_times

if TYPE_CHECKING:
    from runner.explanations import ExplanationDiff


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
            f"probability through it {through_probability(c.factual, f.probabilities):.2f} -> "
            f"{through_probability(c.counterfactual, s.probabilities):.2f}"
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
    """One terminal line of an expectation: PASS / FAIL / XFAIL / XPASS / ERROR, name, where, and why."""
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
    """The name the report gives the run's predictor."""
    return result.predictor.name


def text_summary(result: RunResult) -> str:
    """The terminal summary of a run: per variant its edits, speeds, routes, accuracy, clearances, the true
    future and each expectation with its file:line."""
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
    """report.md of a run: the predictor, the notes, every variant's measures and expectations, and the
    figures (`figures`: {variant id: PNG file name})."""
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
