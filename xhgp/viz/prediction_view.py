"""The paper's prediction figure on the Scene picture: 2 s history dashed black, the recorded future dashed,
K modes coloured by probability (with a colour bar) and drawn wider the more probable they are."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import cm, colors

from xhgp.data.scene import Scene
from xhgp.viz.scene_view import scene_figure


def render_prediction(
    scene: Scene, modes: np.ndarray, probabilities: np.ndarray, out_path: Path, title: str | None = None
) -> Path:
    """modes [K, 12, 2] agent frame (m), probabilities [K]; writes a PNG."""
    fig, ax = scene_figure(scene, title=title)
    norm = colors.Normalize(vmin=0.0, vmax=max(float(probabilities.max()), 1e-6))
    cmap = plt.get_cmap("viridis")
    for k in np.argsort(probabilities):  # the most probable drawn last, on top
        path = np.concatenate([np.zeros((1, 2)), modes[k]])
        ax.plot(
            path[:, 0],
            path[:, 1],
            "-",
            color=cmap(norm(probabilities[k])),
            lw=1.0 + 6.0 * float(probabilities[k]),
            zorder=10,
            alpha=0.9,
            solid_capstyle="round",
        )
        ax.plot(*modes[k, -1], "o", color=cmap(norm(probabilities[k])), ms=3, zorder=11)
    fig.colorbar(
        cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, fraction=0.04, pad=0.02, label="mode probability"
    )
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, bbox_inches="tight")  # keeps the colour bar's labels
    plt.close(fig)
    return out_path
