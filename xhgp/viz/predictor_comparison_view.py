"""Several predictors on one counterfactual: one panel per predictor, its counterfactual modes coloured by
probability (one colour bar for all panels), its factual modes thin grey underneath, edited agents outlined,
dropped lane nodes faded red and, where the town was re-simulated, the simulated future dashed red. Axes in
metres, agent frame."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import cm, colors

from xhgp.data.scene import Scene
from xhgp.viz.counterfactual_view import draw_modes, focus_extent
from xhgp.viz.scene_view import draw_dropped_lanes, draw_scene, highlight_agents, wrap_title

if TYPE_CHECKING:
    from collections.abc import Collection


def render_predictor_comparison(
    out_path: Path,
    factual: Scene,
    counterfactual: Scene,
    panels: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
    edited_ids: Collection[str] = (),
    title: str = "",
    simulated_future: np.ndarray | None = None,
) -> Path:
    """panels: (predictor name, factual modes [K, 12, 2], counterfactual modes [K', 12, 2], counterfactual
    probabilities [K']) per predictor, drawn left to right."""
    ids = set(edited_ids)
    points = [a.position for a in counterfactual.agents if a.instance_token in ids]
    if simulated_future is not None:
        points.append(simulated_future)
    extent = focus_extent([factual, counterfactual], [m for _, f, c, _ in panels for m in (f, c)], points)
    vmax = max(max(float(p.max()) for *_, p in panels), 1e-6)
    norm, cmap = colors.Normalize(vmin=0.0, vmax=vmax), plt.get_cmap("viridis")
    fig, axes = plt.subplots(1, len(panels), figsize=(5.6 * len(panels) + 0.8, 6.2), dpi=110, squeeze=False)
    for ax, (name, factual_modes, modes, probabilities) in zip(axes[0], panels, strict=True):
        draw_scene(ax, counterfactual, extent=extent, title=name, legend=ax is axes[0][-1])
        for m in factual_modes:
            path = np.concatenate([np.zeros((1, 2)), m])
            ax.plot(path[:, 0], path[:, 1], "-", color="0.55", lw=0.8, alpha=0.7, zorder=9)
        draw_modes(ax, modes, probabilities, norm, cmap)
        if simulated_future is not None:
            path = np.concatenate([np.zeros((1, 2)), simulated_future])
            ax.plot(path[:, 0], path[:, 1], "--", color="tab:red", lw=2.0, zorder=12)
        draw_dropped_lanes(ax, factual, counterfactual)
        highlight_agents(ax, counterfactual, ids)
    fig.colorbar(
        cm.ScalarMappable(norm=norm, cmap=cmap),
        ax=list(axes[0]),
        fraction=0.02,
        pad=0.02,
        label="counterfactual mode probability (factual modes grey)",
    )
    if title:
        fig.suptitle(wrap_title(title, 40 * len(panels) + 50), fontsize=8.5)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, bbox_inches="tight")
    plt.close(fig)
    return out_path
