"""Explanations inside a counterfactual run: the factual and the counterfactual prediction explained by the
same method and target, and which interactions gained or lost importance after the edit (edges matched by
stable ids: relation, source id, destination id - an edge only one side has counts 0 on the other)."""

from __future__ import annotations

from dataclasses import dataclass

from xhgp.explain import Explanation

TOP_CHANGES = 8


@dataclass(frozen=True, eq=False)
class ExplanationDiff:
    """factual / counterfactual: the two explanations; changes: (relation, source, destination, factual
    importance, counterfactual importance), the largest absolute changes first."""

    factual: Explanation
    counterfactual: Explanation
    changes: tuple[tuple[str, str, str, float, float], ...]

    def share_change(self) -> dict[str, float]:
        """Per relation, the counterfactual share of the summed importance minus the factual one."""
        a, b = self.factual.relation_share(), self.counterfactual.relation_share()
        return {r: b.get(r, 0.0) - a.get(r, 0.0) for r in sorted(set(a) | set(b))}

    def to_dict(self) -> dict:
        def edge(c: tuple[str, str, str, float, float]) -> dict:
            return {
                "relation": c[0],
                "source": c[1],
                "destination": c[2],
                "factual": round(c[3], 4),
                "counterfactual": round(c[4], 4),
                "change": round(c[4] - c[3], 4),
            }

        return {
            "method": self.factual.method,
            "target": self.factual.target,
            "factual_share": {r: round(v, 4) for r, v in sorted(self.factual.relation_share().items())},
            "counterfactual_share": {
                r: round(v, 4) for r, v in sorted(self.counterfactual.relation_share().items())
            },
            "gained": [edge(c) for c in self.changes if c[4] > c[3]],
            "lost": [edge(c) for c in self.changes if c[4] < c[3]],
            "seconds": round(self.factual.seconds + self.counterfactual.seconds, 4),
        }


def edge_values(e: Explanation) -> dict[tuple[str, str, str], float]:
    return {
        (r, s, d): float(v)
        for r, edges in e.edges.items()
        for s, d, v in zip(edges.sources, edges.destinations, edges.values, strict=True)
    }


def explanation_diff(
    factual: Explanation, counterfactual: Explanation, top: int = TOP_CHANGES
) -> ExplanationDiff:
    a, b = edge_values(factual), edge_values(counterfactual)
    keys = sorted(set(a) | set(b))
    changes = [(*k, a.get(k, 0.0), b.get(k, 0.0)) for k in keys]
    changes.sort(key=lambda c: (-abs(c[4] - c[3]), c[:3]))
    return ExplanationDiff(factual, counterfactual, tuple(c for c in changes[:top] if c[4] != c[3]))
