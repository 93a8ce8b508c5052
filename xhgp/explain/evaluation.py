"""The paper's Table 2 over a split: every method explains every sample's target, then Fidelity+ / Fidelity- /
Sparsity at 0.8 and over a curve of thresholds, and which relations and node types the explanations favour."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from xhgp.data.scene import Scene
from xhgp.explain.explanation import EdgeImportance, Explanation
from xhgp.explain.fidelity import CURVE_THRESHOLDS, THRESHOLD, FidelitySummary, fidelity, summarize
from xhgp.explain.frozen import FrozenSample
from xhgp.explain.registry import METHODS, explain_frozen
from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES
from xhgp.model.xhgp import XHGP
from xhgp.seeds import derived_seed

RANDOM_CONTROL = "random edges"  # as many as GNNExplainer selects, per sample
PAPER_TABLE_2 = {"gnnexplainer": (0.47, 0.97, 0.81), "attention": (0.57, 0.96, 0.64)}  # Fid+, Fid-, Sparsity
SOURCE_TYPE = {et[1]: et[0] for et in EDGE_TYPES}


@dataclass
class MethodResult:
    """One method over the split: summaries per threshold, the mean relation / source-type shares of the
    summed importance, the mean importance per edge of each relation, and the seconds per explanation."""

    method: str
    curve: list[FidelitySummary]
    relation_share: dict[str, float]
    source_type_share: dict[str, float]
    relation_mean: dict[str, float]
    seconds: list[float] = field(default_factory=list)

    @property
    def at_threshold(self) -> FidelitySummary:
        return next(s for s in self.curve if abs(s.threshold - THRESHOLD) < 1e-9)

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "fidelity": self.at_threshold.to_dict(),
            "curve": [s.to_dict() for s in self.curve],
            "relation_share": _rounded(self.relation_share),
            "source_type_share": _rounded(self.source_type_share),
            "relation_mean_importance": _rounded(self.relation_mean),
            "seconds_per_explanation": {
                "mean": round(float(np.mean(self.seconds)), 4),
                "max": round(float(np.max(self.seconds)), 4),
            },
        }


def _rounded(d: dict[str, float]) -> dict[str, float]:
    return {k: round(v, 4) for k, v in sorted(d.items(), key=lambda kv: -kv[1])}


def evaluate_explanations(
    model: XHGP,
    scenes: Sequence[Scene],
    methods: Sequence[str] = tuple(METHODS),
    target: str = "best",
    seed: int = 0,
    thresholds: Sequence[float] = CURVE_THRESHOLDS,
    progress: bool = True,
) -> dict[str, MethodResult]:
    """Explain each scene with each method and score the explanations (`xhgp explain eval`)."""
    thresholds = sorted({*thresholds, THRESHOLD})
    scores = {m: defaultdict(list) for m in methods}
    shares = {m: defaultdict(list) for m in methods}
    types = {m: defaultdict(list) for m in methods}
    means = {m: defaultdict(list) for m in methods}
    seconds = {m: [] for m in methods}
    control = [] if "gnnexplainer" in methods else None
    for scene in tqdm(scenes, desc="explain", unit="sample", disable=not progress):
        graph = build_heterograph(scene)
        frozen = FrozenSample.of(
            model, scene, graph, seed
        )  # one forward: the prediction and what is held fixed
        original = frozen.prediction
        # the fidelity edits mask the sample as the model read it (its lane rules applied)
        scene, graph = frozen.scene, frozen.graph
        for m in methods:
            explanation = explain_frozen(frozen, m, target, seed)
            seconds[m].append(explanation.seconds)
            for s in fidelity(model, scene, graph, explanation, seed, thresholds, original):
                scores[m][s.threshold].append(s)
            share = explanation.relation_share()
            by_type: dict[str, float] = defaultdict(float)
            for relation, v in share.items():
                shares[m][relation].append(v)
                by_type[SOURCE_TYPE[relation]] += v
            for nt, v in by_type.items():
                types[m][nt].append(v)
            for relation, e in explanation.edges.items():
                if e.values.size:
                    means[m][relation].append(float(e.values.mean()))
            if m == "gnnexplainer" and control is not None:
                control += fidelity(
                    model, scene, graph, random_like(explanation, seed), seed, (THRESHOLD,), original
                )
    results = {
        m: MethodResult(
            m,
            [summarize(scores[m][t]) for t in thresholds],
            {r: float(np.mean(v)) for r, v in shares[m].items()},
            {r: float(np.mean(v)) for r, v in types[m].items()},
            {r: float(np.mean(v)) for r, v in means[m].items()},
            seconds[m],
        )
        for m in methods
    }
    if control:
        results[RANDOM_CONTROL] = MethodResult(RANDOM_CONTROL, [summarize(control)], {}, {}, {}, [0.0])
    return results


def random_like(explanation: Explanation, seed: int) -> Explanation:
    """As many edges as `explanation` has at >= 0.8, chosen at random (seeded by the sample), at 1; the
    control that tells what removing that many edges does by itself."""
    flat = [(r, i) for r, e in explanation.edges.items() for i in range(e.values.size)]
    n = sum(int(m.sum()) for m in explanation.important(THRESHOLD).values())
    rng = np.random.default_rng(derived_seed("random-control", int(seed), explanation.token))
    chosen = rng.choice(len(flat), size=min(n, len(flat)), replace=False) if flat else []
    values = {r: np.zeros(e.values.size) for r, e in explanation.edges.items()}
    for k in chosen:
        values[flat[k][0]][flat[k][1]] = 1.0
    edges = {r: EdgeImportance(e.sources, e.destinations, values[r]) for r, e in explanation.edges.items()}
    return Explanation(explanation.token, RANDOM_CONTROL, explanation.target, edges, 0.0)


def table_markdown(results: dict[str, MethodResult], split: str, samples: int) -> str:
    """Table 2 next to the paper's figures, the influence rankings and the times."""
    lines = [
        f"## Explanations of the most probable mode, {split}, {samples} samples (importance >= {THRESHOLD})",
        "",
        "| method | Fidelity+ | Fidelity- | Sparsity | Fid+ ADE (m) | Fid- ADE (m) | paper Fid+ / Fid- / Sparsity | s / explanation |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m, r in results.items():
        s = r.at_threshold
        paper = " / ".join(f"{v:.2f}" for v in PAPER_TABLE_2[m]) if m in PAPER_TABLE_2 else "-"
        lines.append(
            f"| {m} | {s.fid_plus:.2f} | {s.fid_minus:.2f} | {s.sparsity:.2f} | {s.fid_plus_ade:.2f} | "
            f"{s.fid_minus_ade:.2f} | {paper} | {np.mean(r.seconds):.3f} |"
        )
    lines += [
        "",
        f"`{RANDOM_CONTROL}`: per sample, as many random edges as GNNExplainer selects (what removing that many "
        "edges does by itself)",
        "",
        "Influence: mean share of the summed importance (by relation; by source node type)",
        "",
    ]
    methods = {m: r for m, r in results.items() if m != RANDOM_CONTROL}
    for m, r in methods.items():
        rel = ", ".join(f"{k} {v:.2f}" for k, v in _rounded(r.relation_share).items())
        typ = ", ".join(f"{k} {v:.2f}" for k, v in _rounded(r.source_type_share).items())
        lines.append(f"- {m}: {rel}; {typ}")
    lines += [
        "",
        "Threshold curve (Fid+ / Fid- / Sparsity)",
        "",
        "| method | " + " | ".join(f"{s.threshold:.1f}" for s in next(iter(methods.values())).curve) + " |",
        "|---|" + "---|" * len(next(iter(methods.values())).curve),
    ]
    for m, r in methods.items():
        lines.append(
            f"| {m} | "
            + " | ".join(f"{s.fid_plus:.2f} / {s.fid_minus:.2f} / {s.sparsity:.2f}" for s in r.curve)
            + " |"
        )
    return "\n".join(lines) + "\n"
