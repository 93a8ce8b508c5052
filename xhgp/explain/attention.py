"""The model's own attention as an explanation: how much each edge's message reaches the prediction.

The prediction reads the focal agent's encoding and, through the path attention, the lane nodes on the
sampled traversals. Starting from those read-out weights (1 for the focal agent; for each lane node the
probability-weighted path attention it received), importance flows backwards through the layers: an edge
j -> i of relation r in layer l gets alpha_ji (object level) x tau_i(r) (type level, for i's relation r) x
the importance of i after layer l, and passes that on to j; a node keeps its own share through its self
weight (and the residual connection, when the model has one). An edge's importance is the sum over layers,
so a lane's influence through a vehicle counts. Scaled so the most important edge has 1.
"""

from __future__ import annotations

import numpy as np

from xhgp.explain.explanation import EdgeImportance, normalised
from xhgp.explain.frozen import FrozenSample
from xhgp.graph_schema import EDGE_TYPES, FOCAL_INDEX, LANE, NODE_TYPES, VEHICLE


def lane_readout(frozen: FrozenSample) -> np.ndarray:
    """[N_lanes] the probability-weighted path attention each lane node received."""
    n = frozen.graph[LANE].num_nodes
    out = np.zeros(n)
    seq = frozen.paths.sequences.numpy()
    weights = frozen.path_weights.detach().cpu().numpy()
    share = frozen.paths.counts.numpy() / max(frozen.samples, 1)
    for u in range(seq.shape[0]):
        valid = seq[u] >= 0
        np.add.at(out, seq[u][valid], share[u] * weights[u][: valid.size][valid])
    return out


def edge_importance(frozen: FrozenSample) -> dict[tuple, np.ndarray]:
    """Raw (unscaled) importance [E_t] of every edge type's edges."""
    g = frozen.graph
    n = {nt: np.zeros(g[nt].num_nodes or 0) for nt in NODE_TYPES}
    n[VEHICLE][FOCAL_INDEX] = 1.0
    n[LANE] = lane_readout(frozen)
    residual = 1.0 if frozen.model.config.residual else 0.0
    importance = {et: np.zeros(g[et].edge_index.shape[1]) for et in EDGE_TYPES}
    for layer in reversed(frozen.attention):
        prev = {nt: np.zeros_like(v) for nt, v in n.items()}
        types = {nt: w.detach().cpu().numpy() for nt, w in layer["type"].items()}
        for nt in NODE_TYPES:
            self_weight = types[nt][:, 0] + residual if nt in types else 1.0  # pedestrians pass through
            prev[nt] += n[nt] * self_weight
        for et in EDGE_TYPES:
            ei = g[et].edge_index.numpy()
            if ei.shape[1] == 0:
                continue
            alpha = layer["object"][et].detach().cpu().numpy()
            columns = [r for r in EDGE_TYPES if r[2] == et[2]]
            tau = types[et[2]][ei[1], 1 + columns.index(et)]
            share = alpha * tau * n[et[2]][ei[1]]
            importance[et] += share
            np.add.at(prev[et[0]], ei[0], share)
        n = prev
    return importance


def attention_edges(frozen: FrozenSample, target: object = None) -> dict[tuple, np.ndarray]:
    """Importance in [0, 1] per edge type (one scale for every relation). The model's attention does not
    depend on the target: every target of a sample gets the same explanation."""
    raw = edge_importance(frozen)
    top = max((float(v.max()) for v in raw.values() if v.size), default=0.0)
    return {et: normalised(v, top) for et, v in raw.items()}


def to_edge_importance(frozen: FrozenSample, values: dict[tuple, np.ndarray]) -> dict[str, EdgeImportance]:
    from xhgp.graph import node_ids

    ids = node_ids(frozen.scene)
    out = {}
    for et in EDGE_TYPES:
        ei = frozen.graph[et].edge_index
        v = values.get(et, np.zeros(ei.shape[1]))
        out[et[1]] = EdgeImportance(
            tuple(ids[et[0]][int(i)] for i in ei[0]),
            tuple(ids[et[2]][int(i)] for i in ei[1]),
            np.asarray(v, dtype=np.float64),
        )
    return out
