"""One PNG per variant: the factual and counterfactual predictions side by side (`xhgp.viz`); with explanations,
a second PNG of the factual and counterfactual explanations side by side."""

from __future__ import annotations

from pathlib import Path

from runner.results import RunResult
from xhgp.viz.counterfactual_view import render_counterfactual
from xhgp.viz.explanation_view import render_explanation_pair


def variant_figures(result: RunResult, out_dir: Path) -> dict[str, str]:
    """Write `<name>-<variant id>.png` into out_dir for every predicted variant; {variant id: file name}."""
    written = {}
    for v in result.variants:
        if v.summary is None or v.scene is None:
            continue
        factual = result.sample(v.token).factual
        noise = result.sample(v.token).noise.spread
        title = (
            f"{result.name} [{v.label}]  mass moved {v.diff.mass_moved:.2f} (noise {noise.get('mass_moved', 0):.2f}), "
            f"speed at 6 s {factual.mean_speed[-1]:.1f} -> {v.summary.mean_speed[-1]:.1f} m/s\n"
            + "\n".join(v.provenance)
        )
        name = f"{result.name}-{v.id}.png"
        truth = v.ground_truth.truth if v.ground_truth is not None else None
        simulated = truth.future if truth is not None and truth.source == "simulated" else None
        render_counterfactual(
            out_dir / name,
            v.factual_scene,
            v.scene,
            factual.modes,
            factual.probabilities,
            v.summary.modes,
            v.summary.probabilities,
            v.edited_agents,
            title,
            simulated_future=simulated,
            filled_lanes=(factual.filled_lanes, v.summary.filled_lanes),
        )
        written[v.id] = name
        if v.explanation is not None:
            x = v.explanation
            name = f"{result.name}-{v.id}-explanation.png"
            render_explanation_pair(
                out_dir / name,
                v.factual_scene,
                v.scene,
                x.factual,
                x.counterfactual,
                factual.modes[x.factual.details["mode"]],
                v.summary.modes[x.counterfactual.details["mode"]],
                f"{result.name} [{v.label}]: {x.factual.method} explanations of the {x.factual.target} mode",
            )
            written[f"{v.id}.explanation"] = name
    return written
