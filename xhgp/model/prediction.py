"""`Prediction`: what the model says about one sample, typed, in the Scene's own ids and frames."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch_geometric.loader import DataLoader

from xhgp.data.scene import Scene
from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES, LANE, VEHICLE
from xhgp.model.xhgp import XHGP


@dataclass(frozen=True, eq=False)
class Prediction:
    """One sample's prediction.

    modes: [K, 12, 2] float32, agent frame, metres; modes_global: [K, 12, 2] global metres.
    probabilities: [K], the fraction of sampled trajectories in each mode's cluster.
    traversals: the unique sampled lane-node sequences (Scene lane ids) with how many samples took each.
    edge_probabilities: {(source, destination): policy probability} over succ and prox edges (Scene ids);
    goal_probabilities: [N_lanes], the policy's probability of stopping at each node.
    attention: per layer, {"object": {edge type: (edge_index [2, E] graph ids, weights [E])},
    "type": {node type: [N, 1 + R] weights, column 0 = self}}.
    """

    token: str
    modes: np.ndarray
    modes_global: np.ndarray
    probabilities: np.ndarray
    traversals: tuple[tuple[tuple[int, ...], int], ...]
    edge_probabilities: dict[tuple[int, int], float]
    goal_probabilities: np.ndarray
    attention: tuple[dict, ...]


def _local(values: torch.Tensor, ptr: torch.Tensor, b: int) -> torch.Tensor:
    return values[ptr[b] : ptr[b + 1]]


@torch.no_grad()
def predict(model: XHGP, scenes: list[Scene], seed: int = 0, samples: int | None = None) -> list[Prediction]:
    """Predictions for `scenes`, batched, with one seeded generator (the same seed gives the same output)."""
    model.eval()
    graphs = [build_heterograph(s) for s in scenes]
    batch = next(iter(DataLoader(graphs, batch_size=len(graphs))))
    out = model(batch, torch.Generator().manual_seed(seed), samples=samples)
    lane_ptr, veh_ptr = batch[LANE].ptr, batch[VEHICLE].ptr
    src, dst = out.policy_edges
    edge_graph = batch[LANE].batch[src] if src.numel() else src
    results = []
    for b, scene in enumerate(scenes):
        off = int(lane_ptr[b])
        ids = [n.node_id for n in scene.lanes]
        sel = edge_graph == b
        edge_p = {(ids[int(s) - off], ids[int(d) - off]): float(p)
                  for s, d, p in zip(src[sel], dst[sel], out.edge_log_p[sel].exp(), strict=True)}  # fmt: skip
        uniq, counts = out.paths.of_graph(b)
        traversals = tuple(
            (tuple(ids[int(n) - off] for n in seq if n >= 0), int(c))
            for seq, c in sorted(zip(uniq, counts, strict=True), key=lambda sc: -int(sc[1]))
            if (seq >= 0).any()
        )
        layers = []
        for layer in out.attention:
            obj = {}
            for et in EDGE_TYPES:
                ei = batch[et].edge_index
                mine = (ei[1] >= batch[et[2]].ptr[b]) & (ei[1] < batch[et[2]].ptr[b + 1])
                local = ei[:, mine] - torch.stack([batch[et[0]].ptr[b], batch[et[2]].ptr[b]]).unsqueeze(1)
                weights = layer["object"].get(et, torch.zeros(ei.shape[1]))
                obj[et] = (
                    local.numpy(),
                    weights[mine].numpy() if weights.numel() == ei.shape[1] else np.zeros(int(mine.sum())),
                )
            ptrs = {LANE: lane_ptr, VEHICLE: veh_ptr}
            layers.append(
                {
                    "object": obj,
                    "type": {nt: _local(w, ptrs[nt], b).numpy() for nt, w in layer["type"].items()},
                }
            )
        modes = out.modes[b].numpy()
        results.append(Prediction(scene.token, modes, scene.to_global(modes).astype(np.float32), out.probabilities[b].numpy(),
                                  traversals, edge_p, _local(out.goal_log_p.exp(), lane_ptr, b).numpy(), tuple(layers)))  # fmt: skip
    return results
