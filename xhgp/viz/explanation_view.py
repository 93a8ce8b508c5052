"""The paper's explanation figures on the Scene picture: edges drawn wider the more important they are
(vehicle-to-vehicle red, pedestrian-to-vehicle pink, vehicle-to-lane olive, lane-to-lane grey), lane nodes
shaded by importance, and the explained mode. One panel (`render_explanation`), a row per method over
consecutive samples of a scene (the paper's Fig. 5, `render_sequence`), one panel per mode (Fig. 6,
`render_per_mode`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import cm, colors
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from xhgp.data.scene import Scene
from xhgp.explain.explanation import Explanation
from xhgp.viz.scene_view import draw_agents, draw_lanes, wrap_title

if TYPE_CHECKING:
    from matplotlib.figure import Figure

EDGE_COLOURS = {"v2v": "#d62728", "p2v": "#ff69b4", "v2l": "#bcbd22", "succ": "#7f7f7f", "prox": "#17becf"}
LANE_MAP = plt.get_cmap("Blues")
MIN_DRAWN = 0.05  # edges less important than this are not drawn
EXTENT = (-50.0, 50.0, -20.0, 80.0)
ZOOM = (-35.0, 35.0, -15.0, 55.0)  # the small panels of a sequence or of every mode


def node_positions(scene: Scene) -> dict[str, np.ndarray]:
    """Where each node id sits in the picture: lane nodes at their middle pose, agents where they are now."""
    out = {n.key: n.poses[len(n.poses) // 2, :2] for n in scene.lanes}
    for a in (scene.focal, *scene.agents):
        out[a.instance_token] = np.asarray(a.position, float)
    return out


def draw_explanation(
    ax: Axes,
    scene: Scene,
    explanation: Explanation,
    mode: np.ndarray | None = None,
    title: str | None = None,
    extent: tuple[float, float, float, float] = EXTENT,
    legend: bool = True,
) -> None:
    """One explanation on `ax`; `mode` [12, 2] (metres, agent frame) is the explained trajectory."""
    draw_lanes(ax, scene)
    where = node_positions(scene)
    importance = explanation.nodes
    for n in scene.lanes:  # lane importance as shading, under the agents
        v = importance.get(n.key, 0.0)
        if v >= MIN_DRAWN:
            xy = n.poses[:, :2]
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                color=LANE_MAP(0.35 + 0.65 * v),
                lw=1.5 + 5.0 * v,
                alpha=0.8,
                zorder=3,
                solid_capstyle="round",
            )
    draw_agents(ax, scene)
    for relation, edges in explanation.edges.items():
        if relation in ("succ", "prox"):
            continue  # lane-to-lane importance is in the shading
        for s, d, v in zip(edges.sources, edges.destinations, edges.values, strict=True):
            if v < MIN_DRAWN or s not in where or d not in where:
                continue
            p, q = where[s], where[d]
            ax.annotate(
                "",
                xy=q,
                xytext=p,
                zorder=7 if relation != "v2l" else 4,
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": EDGE_COLOURS[relation],
                    "lw": 0.4 + 4.0 * v,
                    "alpha": 0.35 + 0.6 * v,
                    "shrinkA": 2,
                    "shrinkB": 2,
                },
            )
    if mode is not None:
        path = np.concatenate([np.zeros((1, 2)), mode])
        ax.plot(path[:, 0], path[:, 1], "-", color="#2b2b9f", lw=2.2, zorder=10)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m] (ahead)")
    ax.set_title(
        wrap_title(title or f"{explanation.method}, {explanation.target}: {_shares(explanation)}", 70),
        fontsize=8,
    )
    if legend:
        handles = [
            Line2D([], [], color=c, lw=2.5, label=r)
            for r, c in EDGE_COLOURS.items()
            if r not in ("succ", "prox")
        ]
        handles += [
            Line2D([], [], color=LANE_MAP(0.8), lw=4, label="lane importance"),
            Line2D([], [], color="#2b2b9f", lw=2.2, label="explained mode"),
            Line2D([], [], color="#444444", ls="--", label="recorded future"),
        ]
        ax.legend(handles=handles, loc="upper right", fontsize=6.5, framealpha=0.9)


def _finish(fig: Figure, out_path: Path, colourbar_axes: Axes | None = None) -> Path:
    if colourbar_axes is not None:
        fig.colorbar(
            cm.ScalarMappable(norm=colors.Normalize(0, 1), cmap=LANE_MAP),
            ax=colourbar_axes,
            fraction=0.02,
            pad=0.01,
            label="importance",
        )
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, bbox_inches="tight")
    plt.close(fig)
    return out_path


def render_explanation(
    scene: Scene, explanation: Explanation, mode: np.ndarray | None, out_path: Path, title: str | None = None
) -> Path:
    """One panel: the Scene, the explanation and the explained mode; writes a PNG."""
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    draw_explanation(ax, scene, explanation, mode, title)
    return _finish(fig, out_path, ax)


def render_explanation_pair(
    out_path: Path,
    factual: Scene,
    counterfactual: Scene,
    before: Explanation,
    after: Explanation,
    mode_before: np.ndarray,
    mode_after: np.ndarray,
    title: str,
) -> Path:
    """The factual and the counterfactual explanation side by side (`cf run --explain`)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.6), dpi=100)
    draw_explanation(axes[0], factual, before, mode_before, "factual: " + _shares(before))
    draw_explanation(
        axes[1], counterfactual, after, mode_after, "counterfactual: " + _shares(after), legend=False
    )
    fig.suptitle(wrap_title(title), fontsize=9)
    fig.tight_layout()
    return _finish(fig, out_path, axes.tolist())


def _shares(e: Explanation) -> str:
    return ", ".join(f"{r} {v:.2f}" for r, v in sorted(e.relation_share().items(), key=lambda kv: -kv[1]))


def render_sequence(
    rows: dict[str, Sequence[tuple[Scene, Explanation, np.ndarray]]], out_path: Path, title: str = ""
) -> Path:
    """The paper's Fig. 5: one row per method (e.g. gnnexplainer over attention), one column per consecutive
    sample; each cell (Scene, explanation, explained mode [12, 2])."""
    methods = list(rows)
    columns = max(len(r) for r in rows.values())
    fig, axes = plt.subplots(
        len(methods), columns, figsize=(3.6 * columns, 3.9 * len(methods)), dpi=100, squeeze=False
    )
    for i, m in enumerate(methods):
        for j in range(columns):
            ax = axes[i, j]
            if j >= len(rows[m]):
                ax.axis("off")
                continue
            scene, explanation, mode = rows[m][j]
            draw_explanation(
                ax,
                scene,
                explanation,
                mode,
                f"{m}  t+{j * 0.5:.1f} s",
                extent=ZOOM,
                legend=(i == 0 and j == 0),
            )
    fig.suptitle(wrap_title(title), fontsize=9)
    fig.tight_layout()
    return _finish(fig, out_path, axes.ravel().tolist())


def render_per_mode(
    scene: Scene,
    explanations: Sequence[Explanation],
    modes: np.ndarray,
    probabilities: np.ndarray,
    out_path: Path,
    title: str = "",
) -> Path:
    """The paper's Fig. 6: one panel per mode, most probable first; explanations[k] explains modes[k]."""
    n = len(explanations)
    columns = min(5, n)
    rows = -(-n // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 3.9 * rows), dpi=100, squeeze=False)
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.axis("off")
            continue
        draw_explanation(
            ax,
            scene,
            explanations[k],
            modes[k],
            f"mode {k + 1}, p = {probabilities[k]:.2f}",
            extent=ZOOM,
            legend=(k == 0),
        )
    fig.suptitle(wrap_title(title), fontsize=9)
    fig.tight_layout()
    return _finish(fig, out_path, axes.ravel().tolist())
