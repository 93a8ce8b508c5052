"""Fidelity+, Fidelity- and Sparsity of explanations of trajectory predictions (the paper's Table 2).

PyG's `fidelity()` is defined for classifiers only, so these are the trajectory versions (docs/explanations.md):

- the important set S of an explanation is its edges with importance >= threshold (0.8 in the paper);
- G \\ S removes S from message passing and G_S keeps only S; removed edges are gone, not weighted by 0, so
  the attention over the remaining edges is renormalised. The lane graph the policy traverses is unchanged
  (the policy scores every succ / prox edge either way): an explanation is of the encoder's messages;
- the prediction on the edited graph is made with the same seed and the same random stream, and its target
  mode is chosen by the same rule (`best`: the most probable mode, `mode:K`, `minade`);
- the prediction *changes* when that mode's largest pointwise distance to the original target mode exceeds
  2 m (nuScenes' miss threshold) or its end lies on another lane record;
- Fid+ = the share of samples whose prediction changes on G \\ S (high: the explanation is necessary),
  Fid- = the share that changes on G_S (low: the explanation is sufficient), each also as the mean ADE in
  metres between the two target modes (the continuous version);
- Sparsity = 1 - |S| / |E|, all edges of the graph counted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch_geometric.data import HeteroData

from xhgp.data.scene import Scene
from xhgp.explain.explanation import Explanation
from xhgp.graph_schema import EDGE_TYPES
from xhgp.inference import InferenceInput, Prediction, predict_samples
from xhgp.metrics.prediction_measures import nearest_lane
from xhgp.model.xhgp import XHGP

CHANGE_DISTANCE_M = 2.0
THRESHOLD = 0.8
CURVE_THRESHOLDS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


@dataclass(frozen=True)
class SampleFidelity:
    """One explanation's scores at one threshold. changed_*: the prediction changed (2 m or end lane);
    ade_*: metres between the original and the edited target mode; kept / total: |S| and |E|."""

    threshold: float
    changed_without: bool  # on G \ S
    changed_with_only: bool  # on G_S
    ade_without: float
    ade_with_only: float
    kept: int
    total: int

    @property
    def sparsity(self) -> float:
        return 1.0 - self.kept / self.total if self.total else 1.0


@dataclass(frozen=True)
class FidelitySummary:
    """Means over samples at one threshold (fid_plus / fid_minus: shares in [0, 1]; *_ade: metres)."""

    threshold: float
    samples: int
    fid_plus: float
    fid_minus: float
    sparsity: float
    fid_plus_ade: float
    fid_minus_ade: float

    def to_dict(self) -> dict:
        return {k: round(v, 4) if isinstance(v, float) else v for k, v in self.__dict__.items()}


def end_lane(scene: Scene, trajectory: np.ndarray) -> str | None:
    """The lane record (token) whose pose is nearest the trajectory's last point ([12, 2] metres, agent
    frame), None without lanes."""
    nearest = nearest_lane(scene, trajectory[-1])
    return None if nearest is None else nearest[0]


def target_mode_of(prediction: Prediction, scene: Scene, target: str) -> int:
    """The mode `target` names in a prediction (the same rule as `FrozenSample.target_mode`)."""
    order = np.argsort(-prediction.probabilities, kind="stable")
    if target == "best":
        return int(order[0])
    if target.startswith("mode:"):
        return int(order[int(target.split(":", 1)[1]) - 1])
    if target == "minade":
        return int(np.linalg.norm(prediction.modes - scene.focal.future, axis=-1).mean(-1).argmin())
    raise ValueError(f"fidelity is defined for trajectory targets (best, mode:K, minade), not {target!r}")


def changed(scene: Scene, original: np.ndarray, edited: np.ndarray) -> bool:
    """Whether an edited target mode ([12, 2]) differs from the original: > 2 m at some step, or another end lane."""
    if float(np.linalg.norm(edited - original, axis=-1).max()) > CHANGE_DISTANCE_M:
        return True
    return end_lane(scene, edited) != end_lane(scene, original)


def with_messages(graph: HeteroData, keep: dict[str, np.ndarray]) -> HeteroData:
    """A copy of the graph whose messages flow only along the kept edges (relation -> bool [E])."""
    out = graph.clone()
    for et in EDGE_TYPES:
        out[et].message_mask = torch.as_tensor(keep[et[1]], dtype=torch.bool)
    return out


def fidelity(
    model: XHGP,
    scene: Scene,
    graph: HeteroData,
    explanation: Explanation,
    seed: int = 0,
    thresholds: Sequence[float] = (THRESHOLD,),
    original: Prediction | None = None,
) -> list[SampleFidelity]:
    """One sample's scores at each threshold (two predictions per threshold, in one batch)."""
    if original is None:
        original = predict_samples(model, [InferenceInput(scene, graph)], seed=seed)[0]
    reference = original.modes[target_mode_of(original, scene, explanation.target)]
    inputs, sizes = [], []
    for t in thresholds:
        important = explanation.important(t)
        inputs.append(InferenceInput(scene, with_messages(graph, {r: ~m for r, m in important.items()})))
        inputs.append(InferenceInput(scene, with_messages(graph, important)))
        sizes.append((sum(int(m.sum()) for m in important.values()), sum(m.size for m in important.values())))
    edited = predict_samples(model, inputs, seed=seed)
    out = []
    for i, t in enumerate(thresholds):
        without, only = edited[2 * i], edited[2 * i + 1]
        a = without.modes[target_mode_of(without, scene, explanation.target)]
        b = only.modes[target_mode_of(only, scene, explanation.target)]
        out.append(
            SampleFidelity(
                float(t),
                changed(scene, reference, a),
                changed(scene, reference, b),
                float(np.linalg.norm(a - reference, axis=-1).mean()),
                float(np.linalg.norm(b - reference, axis=-1).mean()),
                *sizes[i],
            )
        )
    return out


def summarize(scores: Sequence[SampleFidelity]) -> FidelitySummary:
    """Means over samples of scores at one threshold."""
    if not scores:
        raise ValueError("no scores to summarise")
    thresholds = {s.threshold for s in scores}
    if len(thresholds) != 1:
        raise ValueError(f"scores at several thresholds {sorted(thresholds)}: summarise one at a time")
    n = len(scores)
    return FidelitySummary(
        scores[0].threshold,
        n,
        sum(s.changed_without for s in scores) / n,
        sum(s.changed_with_only for s in scores) / n,
        float(np.mean([s.sparsity for s in scores])),
        float(np.mean([s.ade_without for s in scores])),
        float(np.mean([s.ade_with_only for s in scores])),
    )
