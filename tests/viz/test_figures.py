"""Figures show what was edited: lane ids, dropped nodes, inserted or moved agents, wrapped titles."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tests import scene_builders as sb
from tests.dsl.helpers import run_edit
from xhgp.viz.counterfactual_view import counterfactual_figure
from xhgp.viz.scene_view import DROPPED, HIGHLIGHT, comparison_figure, wrap_title


def _edited():
    base = sb.scene(sb.straight_road().lanes, [sb.agent("car", 3.0, 10.0, speed=4.0)])
    edited = run_edit(base, "op: drop_lanes\nids: [2]\n")
    edited = run_edit(
        edited, "op: insert_agent\nid: stopped_car\ncategory: vehicle.car\nplacement: {at: {x: 0, y: 12}}\n"
    )
    return base, edited


def test_the_comparison_figure_labels_lanes_fades_dropped_nodes_and_outlines_edited_agents():
    base, edited = _edited()
    fig, axes = comparison_figure(base, edited, "x" * 400, {"stopped_car"})
    labels = {t.get_text() for t in axes[0].texts}
    assert {"0", "1", "2"} <= labels  # the ids drop_lanes takes
    red = [
        c
        for c in axes[1].collections
        if len(c.get_edgecolor()) and np.allclose(c.get_edgecolor()[0][:3], matplotlib.colors.to_rgb(DROPPED))
    ]
    assert len(red) == 1 and len(red[0].get_offsets()) == 10  # node 2 (20 poses), every second one drawn
    outlined = [
        p for p in axes[1].patches if np.allclose(p.get_edgecolor()[:3], matplotlib.colors.to_rgb(HIGHLIGHT))
    ]
    assert len(outlined) == 1
    assert "stopped_car" in {t.get_text() for t in axes[1].texts}
    assert all(len(line) <= 110 for line in fig._suptitle.get_text().splitlines())
    plt.close(fig)


def test_the_counterfactual_figure_draws_both_predictions_with_one_colour_bar():
    base, edited = _edited()
    modes = np.stack([np.stack([np.zeros(12), np.arange(1, 13) * v], 1) for v in (1.0, 2.0)])
    fig, axes = counterfactual_figure(
        base, edited, modes, np.array([0.7, 0.3]), modes * 0.5, np.array([0.4, 0.6]), {"stopped_car"}, "title"
    )
    assert len(fig.axes) == 3  # two panels and the colour bar
    assert sum(1 for line in axes[1].lines if len(line.get_xdata()) == 13) >= 2  # each mode from (0, 0)
    plt.close(fig)


def test_long_titles_wrap():
    text = wrap_title("edits[0] insert_agent: " + "word " * 60, 80)
    assert len(text.splitlines()) > 1 and all(len(line) <= 80 for line in text.splitlines())
