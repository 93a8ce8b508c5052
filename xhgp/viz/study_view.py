"""The paper's study figure: the relative change of a metric (%) against a sweep parameter, one line per
scenario with its bootstrap intervals; a parameter within [0, 1] (a recall) is drawn in percent."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def render_study_figure(
    series: dict[str, list[tuple[float, float, float, float]]],
    path: Path,
    param: str,
    metric: str,
    title: str,
) -> Path:
    """series: {scenario: [(parameter value, relative change, its low, its high)]} (fractions); the PNG is
    written to `path` (the caller makes it atomic)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=120)
    for scenario, points in series.items():
        points = sorted(points)
        x = np.array([p[0] for p in points])
        y = np.array([p[1] for p in points]) * 100
        low = y - np.array([p[2] for p in points]) * 100
        high = np.array([p[3] for p in points]) * 100 - y
        scale = 100.0 if np.all(x <= 1.0) else 1.0
        ax.errorbar(
            x * scale,
            y,
            yerr=[np.nan_to_num(low), np.nan_to_num(high)],
            marker="o",
            capsize=3,
            label=scenario,
        )
    ax.axhline(0.0, color="#999999", lw=0.8)
    ax.set_xlabel(f"{param}" + (" (%)" if all(p[0] <= 1.0 for pts in series.values() for p in pts) else ""))
    ax.set_ylabel(f"relative change of {metric} (%)")
    ax.set_title(title, fontsize=9)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    try:
        fig.savefig(path, format="png")
    finally:
        plt.close(fig)
    return path
