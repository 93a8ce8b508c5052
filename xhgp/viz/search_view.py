"""The figure of a search: each searched parameter against the objective's margin (noise-floor units), one
panel per parameter and a row per predictor; failures (margin < 0) in red, the located boundary shaded."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class SearchPoints:
    """One predictor's evaluations: values [N] per parameter (numbers; choices by their index), margins
    [N] (NaN: not measured), and the boundary (parameter, low, high) when one was located."""

    predictor: str
    values: dict[str, np.ndarray]
    margins: np.ndarray
    boundary: tuple[str, float, float] | None = None


def render_search(points: Sequence[SearchPoints], path: Path, title: str) -> Path:
    """Each predictor's margins against each searched parameter (a row per predictor), written to `path`."""
    import matplotlib.pyplot as plt

    names = list(points[0].values)
    rows, cols = len(points), len(names)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), dpi=100, squeeze=False)
    for r, p in enumerate(points):
        failed = p.margins < 0
        for c, name in enumerate(names):
            ax = axes[r][c]
            x = p.values[name]
            ax.axhline(0.0, color="0.4", lw=0.8)
            ax.scatter(x[~failed], p.margins[~failed], s=16, color="tab:blue", label="holds")
            ax.scatter(x[failed], p.margins[failed], s=22, color="tab:red", marker="x", label="fails")
            if p.boundary is not None and p.boundary[0] == name:
                ax.axvspan(p.boundary[1], p.boundary[2], color="tab:orange", alpha=0.3, label="boundary")
            ax.set_xlabel(name)
            ax.set_ylabel(f"{p.predictor}: margin (noise floors)" if c == 0 else "")
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def render_boundary_distribution(boundaries: dict[str, list[float | None]], path: Path, title: str) -> Path:
    """The share of samples whose boundary lies at or below each value (an empirical CDF), one line per
    `scenario / predictor`; samples with no boundary located are counted in the legend."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.8), dpi=100)
    for label, values in boundaries.items():
        found = np.sort([v for v in values if v is not None])
        missing = len(values) - len(found)
        if len(found):
            share = np.r_[0.0, np.arange(1, len(found) + 1) / len(values)]
            ax.step(
                np.r_[found[0], found],
                share,
                where="post",
                label=f"{label} ({missing} of {len(values)} not located)",
            )
        else:
            ax.plot([], [], label=f"{label} (none located on {len(values)} samples)")
    ax.set_xlabel("boundary (midpoint of the located interval)")
    ax.set_ylabel("share of samples")
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
