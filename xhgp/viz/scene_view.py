"""The Scene picture, in the focal agent's frame: the base every later figure draws on.

Lane nodes as centrelines with direction arrows, stop lines / turn stops / crosswalks / traffic lights marked
on their poses, agents as oriented boxes coloured by type, 2 s histories dashed, the focal agent's recorded
future dashed, and optionally the heterograph's edges by type. Axes in metres: +y is the focal heading.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon as MplPolygon

from xhgp.data.geometry import agent_box
from xhgp.data.scene import Scene
from xhgp.viz.sample_view import COLOURS, agent_colour

if TYPE_CHECKING:
    from collections.abc import Collection, Sequence

    from torch_geometric.data import HeteroData

FLAG_STYLE = (  # per LANE_FLAGS index: marker, colour, label
    ("s", "#d62728", "stop line"),
    ("v", "#ff7f0e", "turn stop"),
    ("o", "#e6b800", "crosswalk"),
    ("^", "#9467bd", "traffic light"),
)
EDGE_STYLE = {
    "succ": ("#555555", "-"),
    "prox": ("#17becf", ":"),
    "v2l": ("#bcbd22", "-"),
    "v2v": ("#1f77b4", "-"),
    "p2v": ("#2ca02c", "-"),
}


HIGHLIGHT = "#e600e6"  # inserted or moved agents
DROPPED = "#d62728"  # lane nodes an edit removed
FILLED = "#1f77b4"  # lane nodes a model's lane rules filled in


def draw_lanes(ax: Axes, scene: Scene, label_ids: bool = False) -> None:
    """Lane centrelines with direction arrows and flags; `label_ids` writes each node's id (as `drop_lanes:
    {ids: [...]}` takes them) at its middle pose. One artist per kind (centrelines, arrows, each flag), not
    per lane node: a figure is redrawn on every save under `cf run --watch`."""
    lines = [node.poses[:, :2] for node in scene.lanes]
    ax.add_collection(LineCollection(lines, colors="#9a9a9a", linewidths=1.0, zorder=2))
    middles = [xy[len(xy) // 2 : len(xy) // 2 + 2] for xy in lines if len(xy) >= 3]  # [2, 2] each
    if middles:
        tails = np.array([m[0] for m in middles])
        step = np.array([m[1] - m[0] for m in middles])
        step /= np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-9)
        ax.quiver(
            tails[:, 0],
            tails[:, 1],
            step[:, 0],
            step[:, 1],
            color="#9a9a9a",
            zorder=2,
            angles="xy",
            scale_units="xy",
            scale=0.5,
            width=0.003,
            headwidth=5.5,
            headlength=6.0,
            headaxislength=5.5,
            pivot="tail",
        )
    if label_ids:
        for node, xy in zip(scene.lanes, lines, strict=True):
            ax.text(
                *xy[len(xy) // 2],
                str(node.node_id),
                fontsize=5.5,
                color="#555555",
                zorder=4,
                ha="center",
                va="bottom",
                clip_on=True,
            )
    for k, (marker, colour, _) in enumerate(FLAG_STYLE):
        flagged = [node.poses[node.flags[:, k], :2] for node in scene.lanes]
        points = np.concatenate(flagged) if flagged else np.zeros((0, 2))
        if len(points):
            ax.scatter(points[:, 0], points[:, 1], marker=marker, s=14, color=colour, zorder=3, linewidths=0)


def draw_dropped_lanes(ax: Axes, base: Scene, edited: Scene) -> int:
    """The lane nodes of `base` that `edited` no longer has, as faded red circles; returns how many."""
    kept = {n.key for n in edited.lanes}
    dropped = [n for n in base.lanes if n.key not in kept]
    for node in dropped:
        xy = node.poses[:, :2]
        ax.scatter(
            xy[::2, 0], xy[::2, 1], s=22, facecolors="none", edgecolors=DROPPED, alpha=0.45, lw=0.9, zorder=3
        )
    return len(dropped)


def draw_filled_lanes(ax: Axes, lanes: Sequence[np.ndarray]) -> int:
    """The lane nodes a model's lane rules filled in (poses [P, 2] each, agent frame) as dashed blue lines,
    with a note in the panel's corner when there are any; returns how many."""
    drawn = [xy for xy in lanes if len(xy) > 1]
    if drawn:
        ax.add_collection(LineCollection(drawn, colors=FILLED, linestyles="--", linewidths=1.3, zorder=3))
        ax.text(
            0.01,
            0.01,
            "dashed blue: lanes the model filled in",
            transform=ax.transAxes,
            fontsize=6.5,
            color=FILLED,
            va="bottom",
            ha="left",
        )
    return len(drawn)


def highlight_agents(ax: Axes, scene: Scene, ids: Collection[str]) -> None:
    """Outline the agents with these ids (inserted or moved by an edit) and write their ids."""
    for agent in (scene.focal, *scene.agents):
        if agent.instance_token in ids:
            ax.add_patch(MplPolygon(agent_box(agent), closed=True, fc="none", ec=HIGHLIGHT, lw=2.0, zorder=9))
            x, y = agent.position
            ax.text(
                x + 1.2,
                y + 1.2,
                agent.instance_token[:14],
                fontsize=6.5,
                color=HIGHLIGHT,
                zorder=9,
                clip_on=True,
            )


def draw_agents(ax: Axes, scene: Scene, focal_colour: str = COLOURS["focal"]) -> None:
    """Agents as oriented boxes coloured by type (the focal agent above the others), their 2 s histories
    dashed, the focal agent's recorded future dashed grey; one collection per layer."""
    others = scene.agents
    colours = [agent_colour(a.category) for a in others]
    ax.add_collection(
        PolyCollection(
            [agent_box(a) for a in others], facecolors=colours, edgecolors="k", linewidths=0.4, zorder=6
        )
    )
    ax.add_patch(MplPolygon(agent_box(scene.focal), closed=True, fc=focal_colour, ec="k", lw=0.4, zorder=7))
    histories = [(a.history[a.history_mask, :2], c, 0.8) for a, c in zip(others, colours, strict=True)]
    histories.append((scene.focal.history[scene.focal.history_mask, :2], "k", 1.2))
    drawn = [(xy, c, w) for xy, c, w in histories if len(xy) > 1]
    if drawn:
        ax.add_collection(
            LineCollection(
                [xy for xy, _, _ in drawn],
                colors=[c for _, c, _ in drawn],
                linewidths=[w for _, _, w in drawn],
                linestyles="--",
                zorder=5,
            )
        )
    future = np.concatenate([np.zeros((1, 2)), scene.focal.future])
    ax.plot(future[:, 0], future[:, 1], "--", color="#444444", lw=1.4, zorder=8)


def draw_edges(ax: Axes, scene: Scene, graph: HeteroData) -> None:
    """Heterograph edges by type, between node positions (lanes: middle pose; agents: position now)."""
    from xhgp.graph_schema import EDGE_TYPES

    lane_xy = np.array([n.poses[len(n.poses) // 2, :2] for n in scene.lanes]).reshape(-1, 2)
    veh_xy = np.array([a.position for a in (scene.focal, *scene.vehicles())]).reshape(-1, 2)
    ped_xy = np.array([a.position for a in scene.pedestrians()]).reshape(-1, 2)
    where = {"lane": lane_xy, "vehicle": veh_xy, "pedestrian": ped_xy}
    for src, rel, dst in EDGE_TYPES:
        colour, style = EDGE_STYLE[rel]
        ei = graph[(src, rel, dst)].edge_index.numpy()
        for a, b in ei.T:
            p, q = where[src][a], where[dst][b]
            ax.plot([p[0], q[0]], [p[1], q[1]], style, color=colour, lw=0.5, alpha=0.5, zorder=1)


def draw_scene(
    ax: Axes,
    scene: Scene,
    graph: HeteroData | None = None,
    extent: tuple[float, float, float, float] = (-50.0, 50.0, -20.0, 80.0),
    title: str | None = None,
    legend: bool = True,
    label_ids: bool = False,
) -> None:
    """Draw the Scene on `ax` (lanes, agents, histories, future, optionally the graph's edges)."""
    draw_lanes(ax, scene, label_ids)
    draw_agents(ax, scene)
    if graph is not None:
        draw_edges(ax, scene, graph)
    if legend:
        handles = [Line2D([], [], marker=m, color=c, ls="", label=lbl) for m, c, lbl in FLAG_STYLE]
        handles += [
            Line2D([], [], color="k", ls="--", label="history (2 s)"),
            Line2D([], [], color="#444444", ls="--", label="recorded future (6 s)"),
        ]
        if graph is not None:
            handles += [Line2D([], [], color=c, ls=st, label=rel) for rel, (c, st) in EDGE_STYLE.items()]
        ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.9)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m] (right of the focal agent)")
    ax.set_ylabel("y [m] (ahead)")
    ax.set_title(
        title or f"{scene.token[:8]}…  {len(scene.lanes)} lane nodes, {len(scene.agents)} agents", fontsize=9
    )


def scene_figure(
    scene: Scene,
    graph: HeteroData | None = None,
    extent: tuple[float, float, float, float] = (-50.0, 50.0, -20.0, 80.0),
    title: str | None = None,
    label_ids: bool = False,
) -> tuple[Figure, Axes]:
    """A matplotlib (figure, axes) of the Scene; later figures add predictions on the same axes."""
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    draw_scene(ax, scene, graph, extent, title, label_ids=label_ids)
    fig.tight_layout()
    return fig, ax


def wrap_title(text: str, width: int = 110) -> str:
    """Long provenance lines wrapped instead of cut off at the figure's edge."""
    return "\n".join(textwrap.fill(line, width, subsequent_indent="    ") for line in text.splitlines())


def comparison_figure(
    factual: Scene,
    edited: Scene,
    title: str,
    edited_ids: Collection[str] = (),
    extent: tuple[float, float, float, float] = (-50.0, 50.0, -20.0, 80.0),
) -> tuple[Figure, np.ndarray]:
    """Factual and counterfactual Scenes side by side, same axes limits, lane node ids labelled; agents an
    edit inserted or moved outlined, lane nodes it dropped as faded red circles."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.8), dpi=100)
    draw_scene(axes[0], factual, extent=extent, title="factual", legend=False, label_ids=True)
    draw_scene(axes[1], edited, extent=extent, title="counterfactual", label_ids=True)
    draw_dropped_lanes(axes[1], factual, edited)
    highlight_agents(axes[1], edited, set(edited_ids))
    fig.suptitle(wrap_title(title), fontsize=9)
    fig.tight_layout()
    return fig, axes


def render_scene(scene: Scene, out_path: Path, graph: HeteroData | None = None, **kwargs) -> Path:
    fig, _ = scene_figure(scene, graph, **kwargs)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path)
    plt.close(fig)
    return out_path
