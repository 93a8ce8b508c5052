"""`Explanation`: how much each edge of a sample's heterograph matters for one target of the prediction, in
stable ids (edges as source id -> destination id per relation; lane nodes `token:piece`, agents by token)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class EdgeImportance:
    """One relation's edges and their importance in [0, 1] (1 = the most important edge of the explanation)."""

    sources: tuple[str, ...]
    destinations: tuple[str, ...]
    values: np.ndarray  # [E] float64

    def top(self, n: int = 5) -> list[tuple[str, str, float]]:
        """The `n` most important edges as (source id, destination id, importance), most important first."""
        order = np.argsort(-self.values, kind="stable")[:n]
        return [(self.sources[i], self.destinations[i], float(self.values[i])) for i in order]


@dataclass(frozen=True, eq=False)
class Explanation:
    """An explanation of one sample's prediction.

    method: attention, gnnexplainer or ig; target: what was explained (`best`, `mode:K`, `minade`,
    `route:LANE`); edges: relation -> EdgeImportance (every relation, possibly empty); nodes: node id ->
    importance in [0, 1] (the largest importance of an edge leaving or entering it); seconds: wall time."""

    token: str
    method: str
    target: str
    edges: dict[str, EdgeImportance]
    seconds: float
    details: dict = field(default_factory=dict)

    @property
    def nodes(self) -> dict[str, float]:
        """{node id: its largest incident edge importance} over every relation."""
        out: dict[str, float] = {}
        for e in self.edges.values():
            for s, d, v in zip(e.sources, e.destinations, e.values, strict=True):
                out[s] = max(out.get(s, 0.0), float(v))
                out[d] = max(out.get(d, 0.0), float(v))
        return out

    def relation_share(self) -> dict[str, float]:
        """Each relation's share of the summed importance (the influence ranking of one explanation)."""
        totals = {r: float(e.values.sum()) for r, e in self.edges.items()}
        total = sum(totals.values()) or 1.0
        return {r: v / total for r, v in totals.items()}

    def important(self, threshold: float = 0.8) -> dict[str, np.ndarray]:
        """Per relation, the boolean [E] mask of the edges with importance >= threshold (the paper's m >= 0.8)."""
        return {r: e.values >= threshold for r, e in self.edges.items()}

    def to_dict(self) -> dict:
        """The explanation as plain JSON types."""
        return {
            "token": self.token,
            "method": self.method,
            "target": self.target,
            "seconds": round(self.seconds, 4),
            "details": self.details,
            "edges": {
                r: [
                    {"source": s, "destination": d, "importance": round(float(v), 6)}
                    for s, d, v in zip(e.sources, e.destinations, e.values, strict=True)
                ]
                for r, e in self.edges.items()
            },
        }

    def to_json(self) -> str:
        """The explanation as indented JSON text, keys sorted."""
        return json.dumps(self.to_dict(), indent=1, sort_keys=True)


def normalised(values: np.ndarray, scale: float | None = None) -> np.ndarray:
    """Importances scaled into [0, 1] by `scale` (default: the largest absolute value)."""
    values = np.abs(np.asarray(values, dtype=np.float64))
    top = scale if scale is not None else (float(values.max()) if values.size else 0.0)
    return values / top if top > 0 else np.zeros_like(values)
