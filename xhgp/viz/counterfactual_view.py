"""The runner's figure in the paper's style: factual and counterfactual predictions side by side.

Modes coloured by probability (one colour bar for both panels) and drawn wider the more probable they are,
the focal agent's history dashed black, its recorded future dashed grey, agents an edit inserted or moved
outlined in magenta, lane nodes an edit dropped as faded red circles, and, where the town was re-simulated,
the simulated counterfactual future dashed red on the counterfactual panel. Axes in metres, agent frame.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import cm, colors
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from xhgp.constants import SCENE_EXTENT
from xhgp.data.scene import Scene
from xhgp.viz.scene_view import (
    draw_dropped_lanes,
    draw_filled_lanes,
    draw_scene,
    highlight_agents,
    wrap_title,
)

if TYPE_CHECKING:
    from collections.abc import Collection, Sequence

MARGIN_M = 12.0


def draw_modes(
    ax: Axes, modes: np.ndarray, probabilities: np.ndarray, norm: colors.Normalize, cmap: colors.Colormap
) -> None:
    """modes [K, 12, 2] agent frame (m), probabilities [K]; the most probable drawn last, on top."""
    for k in np.argsort(probabilities, kind="stable"):
        path = np.concatenate([np.zeros((1, 2)), modes[k]])
        colour = cmap(norm(probabilities[k]))
        ax.plot(
            path[:, 0],
            path[:, 1],
            "-",
            color=colour,
            lw=1.0 + 6.0 * float(probabilities[k]),
            zorder=10,
            alpha=0.9,
            solid_capstyle="round",
        )
        ax.plot(*modes[k, -1], "o", color=colour, ms=3, zorder=11)


def focus_extent(
    scenes: list[Scene], modes: list[np.ndarray], points: Sequence[np.ndarray] = ()
) -> tuple[float, float, float, float]:
    """A square view around everything that matters (modes, recorded future, given points), within the Scene."""
    xy = [m.reshape(-1, 2) for m in modes] + [s.focal.future for s in scenes] + [np.zeros((1, 2))]
    xy += [np.asarray(p, dtype=float).reshape(-1, 2) for p in points]
    pts = np.concatenate(xy)
    lo, hi = pts.min(0) - MARGIN_M, pts.max(0) + MARGIN_M
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 20.0)
    x0, x1, y0, y1 = SCENE_EXTENT
    return (
        max(x0, centre[0] - half),
        min(x1, centre[0] + half),
        max(y0, centre[1] - half),
        min(y1, centre[1] + half),
    )


def counterfactual_figure(
    factual: Scene,
    counterfactual: Scene,
    factual_modes: np.ndarray,
    factual_probabilities: np.ndarray,
    cf_modes: np.ndarray,
    cf_probabilities: np.ndarray,
    edited_ids: Collection[str] = (),
    title: str = "",
    subtitles: tuple[str, str] = ("factual", "counterfactual"),
    simulated_future: np.ndarray | None = None,
    filled_lanes: tuple[Sequence[np.ndarray], Sequence[np.ndarray]] = ((), ()),
) -> tuple[Figure, np.ndarray]:
    """(figure, axes) of the two predictions on their Scenes; simulated_future [12, 2] m agent frame;
    filled_lanes: per panel, the poses [P, 2] of the lane nodes the model filled in (drawn dashed)."""
    ids = set(edited_ids)
    edited_xy = [a.position for a in counterfactual.agents if a.instance_token in ids]
    if simulated_future is not None:
        edited_xy.append(simulated_future)
    extent = focus_extent([factual, counterfactual], [factual_modes, cf_modes], edited_xy)
    vmax = max(float(factual_probabilities.max()), float(cf_probabilities.max()), 1e-6)
    norm, cmap = colors.Normalize(vmin=0.0, vmax=vmax), plt.get_cmap("viridis")
    title = wrap_title(title, 130) if title else ""
    title_lines = len(title.splitlines())
    height = 5.9 + 0.17 * title_lines  # inches: the panels, then a line of title each
    fig, axes = plt.subplots(1, 2, figsize=(12.5, height), dpi=110)
    # A fixed layout, so saving draws the figure once (bbox_inches="tight" draws it twice: a third of a
    # save under cf run --watch); the top margin leaves room for the title's lines.
    fig.subplots_adjust(
        left=0.055,
        right=0.905,
        bottom=0.5 / height,
        top=1.0 - (0.35 + 0.17 * title_lines) / height,
        wspace=0.16,
    )
    for ax, scene, modes, probs, sub in (
        (axes[0], factual, factual_modes, factual_probabilities, subtitles[0]),
        (axes[1], counterfactual, cf_modes, cf_probabilities, subtitles[1]),
    ):
        draw_scene(ax, scene, extent=extent, title=sub, legend=ax is axes[1])
        draw_modes(ax, modes, probs, norm, cmap)
    for ax, lanes in zip(axes, filled_lanes, strict=True):
        draw_filled_lanes(ax, lanes)
    if simulated_future is not None:
        path = np.concatenate([np.zeros((1, 2)), simulated_future])
        (line,) = axes[1].plot(
            path[:, 0], path[:, 1], "--", color="tab:red", lw=2.2, zorder=12, label="simulated future"
        )
        axes[1].plot(*simulated_future[-1], "x", color="tab:red", ms=7, mew=2, zorder=12)
        scene_legend = axes[1].get_legend()
        axes[1].legend(handles=[line], loc="upper left", fontsize=7, framealpha=0.85)
        if scene_legend is not None:
            axes[1].add_artist(scene_legend)
    draw_dropped_lanes(axes[1], factual, counterfactual)
    highlight_agents(axes[1], counterfactual, ids)
    highlight_agents(axes[0], factual, ids)
    bar = fig.add_axes((0.925, axes[1].get_position().y0, 0.013, axes[1].get_position().height))
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), cax=bar, label="mode probability")
    if title:
        fig.suptitle(title, fontsize=8.5, y=0.995, va="top")
    return fig, axes


def render_counterfactual(out_path: Path, *args, **kwargs) -> Path:
    """`counterfactual_figure(*args, **kwargs)` written to `out_path` (PNG)."""
    fig, _ = counterfactual_figure(*args, **kwargs)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path)
    plt.close(fig)
    return out_path
