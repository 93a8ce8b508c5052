"""`predict_samples`: the single function from compiled inputs to typed `Prediction`s, and `forward_pass`,
its forward on a batch (what training's validation and the benchmarks call on batches without Scenes).

A sample's prediction depends on its graph, the run seed and its stream key only: every sample draws from
its own random stream, seeded by (run seed, stream key) (`xhgp.model.streams`), and the model's arithmetic
is the same for a row wherever it sits in a batch. So `batch_size` changes speed, never numbers, and a
counterfactual variant run with its factual sample's stream key sees the same random draws as the factual.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import islice

import numpy as np
import torch
from torch_geometric.data import HeteroData
from tqdm import tqdm

from xhgp.data.scene import LaneNode, Scene
from xhgp.errors import UserError
from xhgp.graph import node_ids
from xhgp.graph_batch import batch_graphs
from xhgp.graph_schema import EDGE_TYPES, LANE, NODE_TYPES, PROX, SUCC, VEHICLE
from xhgp.inference.mode_leaders import leader_arrays, mode_leaders
from xhgp.inference.prediction import EdgeWeights, LayerAttention, Prediction, TypeWeights
from xhgp.model.streams import SampleStreams
from xhgp.model.xhgp import XHGP, ModelOutput


@dataclass(frozen=True)
class InferenceInput:
    """One sample to predict: its Scene, the graph the model sees (built from the Scene when None; a
    graph-level edit passes its edited graph), the key of its random stream (default: the Scene's
    prediction token, so an edited copy of a sample keeps the factual sample's stream), and optionally its
    own run seed (the noise floor predicts one sample at several seeds in one call)."""

    scene: Scene
    graph: HeteroData | None = None
    stream: str | None = None
    seed: int | None = None  # the run seed of this input (default: the call's)

    @property
    def stream_key(self) -> str:
        """The key of the input's random stream: `stream`, else its Scene's token."""
        return self.stream if self.stream is not None else self.scene.token


def check_inputs(scene: Scene, graph: HeteroData) -> dict[str, list[str]]:
    """The graph must be the Scene's (same nodes) and finite everywhere; else one clear error. Returns the
    Scene's `node_ids`."""
    ids = node_ids(scene)
    for nt in NODE_TYPES:
        n = graph[nt].num_nodes or 0
        if n != len(ids[nt]):
            raise ValueError(f"sample {scene.token}: the graph has {n} {nt} nodes, its Scene {len(ids[nt])}")
        if not torch.isfinite(graph[nt].x).all():
            bad = sorted({ids[nt][int(i)] for i in torch.nonzero(~torch.isfinite(graph[nt].x))[:, 0]})
            raise UserError(
                f"sample {scene.token}: non-finite {nt} features (NaN or inf) for {', '.join(bad[:5])}; "
                "an edit produced an impossible value - check its numbers"
            )
    return ids


def in_eval_mode(model: torch.nn.Module) -> None:
    """Put every module of `model` in eval mode, unless all of them are already (`Module.eval()` sets the
    flag on every submodule through `__setattr__`, a cost a batch-1 prediction would pay on every call)."""
    if any(m.training for m in model.modules()):
        model.eval()


def forward_pass(
    model: XHGP,
    batch: HeteroData,
    seeds: Sequence[int],
    stream_keys: Sequence[str],
    samples: int | None = None,
    for_autograd: bool = False,
) -> ModelOutput:
    """The model on a batch in eval mode, without gradients, graph i drawing from its own random stream
    seeded by (seeds[i], stream_keys[i]); `samples` traversals per graph (None: the model's own number).

    It runs in `torch.inference_mode` (about a sixth faster than `no_grad` at batch 1: no view or version
    tracking), so its outputs cannot enter a computation that records gradients later; `for_autograd`
    runs it under `no_grad` instead, for callers that do that (explanations hold its outputs fixed)."""
    in_eval_mode(model)
    streams = SampleStreams(
        tuple(
            SampleStreams.for_tokens(s, [key]).generators[0]
            for s, key in zip(seeds, stream_keys, strict=True)
        )
    )
    with torch.no_grad() if for_autograd else torch.inference_mode():
        return model(batch, streams, samples=samples)


@dataclass(frozen=True, eq=False)
class ForwardPass:
    """One forward of the model over a chunk of inputs: the batch it saw (on the model's device) and its raw
    outputs (sampled traversals, latents, mode assignment, attention: what an explanation holds fixed)."""

    batch: HeteroData
    output: ModelOutput


def predict_samples(
    model: XHGP,
    inputs: Sequence[InferenceInput | Scene],
    seed: int = 0,
    samples: int | None = None,
    batch_size: int = 32,
    progress: bool = False,
    desc: str = "predict",
    forwards: list[ForwardPass] | None = None,
) -> list[Prediction]:
    """Predictions for `inputs` (Scenes or `InferenceInput`s), in order, `batch_size` graphs per forward.
    `forwards`, when given, receives each forward's `ForwardPass` in order (explanations build their
    `FrozenSample` from it instead of running the model again)."""
    items = [i if isinstance(i, InferenceInput) else InferenceInput(i) for i in inputs]
    device = next(model.parameters()).device
    on_cpu = device.type == "cpu"  # then PyG's `to` and `cpu` would visit every tensor to change nothing
    results: list[Prediction] = []
    bar = tqdm(total=len(items), desc=desc, unit="sample", disable=not progress)
    for_autograd = forwards is not None
    with torch.no_grad() if for_autograd else torch.inference_mode():
        for start in range(0, len(items), max(1, batch_size)):
            chunk = items[start : start + max(1, batch_size)]
            scenes, graphs = zip(*(model.prepared(it.scene, it.graph) for it in chunk), strict=True)
            ids = [check_inputs(s, g) for s, g in zip(scenes, graphs, strict=True)]
            batch = batch_graphs(list(graphs)) if on_cpu else batch_graphs(list(graphs)).to(device)
            seeds = [seed if it.seed is None else it.seed for it in chunk]
            out = forward_pass(model, batch, seeds, [it.stream_key for it in chunk], samples, for_autograd)
            if forwards is not None:
                forwards.append(ForwardPass(batch, out))
            filled = [s.lanes[len(it.scene.lanes) :] for it, s in zip(chunk, scenes, strict=True)]
            results += _split(out, batch if on_cpu else batch.cpu(), list(scenes), ids, seeds, filled)
            bar.update(len(chunk))
    bar.close()
    return results


def _array(t: torch.Tensor) -> np.ndarray:
    """`t` as a numpy array (sharing its memory when it is on the CPU and records no gradient)."""
    return t.numpy() if t.device.type == "cpu" and not t.requires_grad else t.detach().cpu().numpy()


def _groups(graph_of: np.ndarray, num_graphs: int) -> list[np.ndarray]:
    """Per graph, the positions whose graph index is that graph (in their original order)."""
    order = np.argsort(graph_of, kind="stable")
    bounds = np.cumsum(np.bincount(graph_of, minlength=num_graphs))[:-1]
    return np.split(order, bounds)


def _split(
    out: ModelOutput,
    batch: HeteroData,
    scenes: list[Scene],
    node_ids_of: list[dict],
    seeds: list[int],
    filled: list[tuple[LaneNode, ...]],
) -> list[Prediction]:
    """Per-graph Predictions from a batch's outputs (numpy and Python lists: no per-element tensor access);
    node_ids_of: each Scene's `node_ids`; filled: the lane nodes the model's rules added to each Scene."""
    num_graphs = len(scenes)
    ptr = {nt: batch[nt].ptr.numpy() for nt in NODE_TYPES}
    lane_graph = batch[LANE].batch.numpy()
    src, dst = _array(out.policy_edges)
    edge_p, goal_p = _array(out.edge_log_p.exp()), _array(out.goal_log_p.exp())
    edge_log_p, goal_log_p = _array(out.edge_log_p), _array(out.goal_log_p)
    policy_groups = _groups(lane_graph[src], num_graphs)
    visited = torch.cat([batch[SUCC].visited, batch[PROX].visited]).numpy()
    init, goal = batch[LANE].init.numpy(), batch[LANE].goal.numpy()
    lane_groups = _groups(lane_graph, num_graphs)
    edge_index = {et: batch[et].edge_index.numpy() for et in EDGE_TYPES}
    edge_groups = {
        et: _groups(batch[et[2]].batch.numpy()[edge_index[et][1]], num_graphs) for et in EDGE_TYPES
    }
    type_columns = {nt: ("self", *(et[1] for et in EDGE_TYPES if et[2] == nt)) for nt in (LANE, VEHICLE)}
    attention = [
        (
            {et: _array(layer["object"][et]) for et in EDGE_TYPES},
            {nt: _array(w) for nt, w in layer["type"].items()},
        )
        for layer in out.attention
    ]
    samples = int(out.traversals.shape[1])
    modes_all, probs_all = _array(out.modes), _array(out.probabilities)
    leaders = (
        mode_leaders(
            leader_arrays(out.leaders, out.paths.inverse, out.assignment, ptr),
            node_ids_of,
            ptr,
            int(modes_all.shape[1]),
        )
        if out.leaders is not None
        else None
    )
    path_groups = _groups(out.paths.graph.numpy(), num_graphs)
    sequences, counts = out.paths.sequences.numpy(), out.paths.counts.numpy()

    predictions = []
    for b, (scene, ids) in enumerate(zip(scenes, node_ids_of, strict=True)):
        lane_off = int(ptr[LANE][b])
        lane_ids = ids[LANE]
        mine, lanes = policy_groups[b], lane_groups[b]
        local_src, local_dst = (src[mine] - lane_off).tolist(), (dst[mine] - lane_off).tolist()
        edges_p = {
            (lane_ids[s], lane_ids[d]): p
            for s, d, p in zip(local_src, local_dst, edge_p[mine].tolist(), strict=True)
        }
        goals_p = dict(
            zip([lane_ids[i] for i in (lanes - lane_off).tolist()], goal_p[lanes].tolist(), strict=True)
        )
        bc = -float(
            edge_log_p[mine][visited[mine]].sum(dtype=np.float64)
            + goal_log_p[lanes][goal[lanes]].sum(dtype=np.float64)
        )
        traversals = _traversals(sequences[path_groups[b]], counts[path_groups[b]], lane_ids, lane_off)
        starts = tuple(lane_ids[i - lane_off] for i in lanes[init[lanes]].tolist())
        edges = _graph_edges(b, ids, ptr, edge_index, edge_groups)  # the same in every layer
        layers = [
            _layer_attention(objects, types, b, ids, ptr, edges, type_columns) for objects, types in attention
        ]
        modes = modes_all[b]
        predictions.append(
            Prediction(
                scene.token,
                seeds[b],
                modes,
                scene.to_global(modes),
                probs_all[b],
                samples,
                tuple(traversals),
                starts,
                edges_p,
                goals_p,
                tuple(layers),
                bc,
                leaders[b] if leaders is not None else (),
                filled[b],
            )
        )
    return predictions


def _traversals(
    sequences: np.ndarray, counts: np.ndarray, lane_ids: list, lane_off: int
) -> list[tuple[tuple, int]]:
    """One graph's distinct traversals as (lane node ids, samples), most taken first (ties by ids); a
    traversal with no node is left out. sequences: [U, T] batch node indices, -1 after the goal."""
    on_node = sequences >= 0
    ids = iter([lane_ids[i] for i in (sequences[on_node] - lane_off).tolist()])  # row by row, in order
    traversals = [
        (tuple(islice(ids, n)), c) for n, c in zip(on_node.sum(1).tolist(), counts.tolist(), strict=True)
    ]
    traversals = [(keys, c) for keys, c in traversals if keys]
    traversals.sort(key=lambda kc: (-kc[1], kc[0]))
    return traversals


def _graph_edges(
    b: int, ids: dict, ptr: dict, edge_index: dict, edge_groups: dict
) -> dict[tuple, tuple[np.ndarray, tuple[str, ...], tuple[str, ...]]]:
    """Graph `b`'s edges per edge type: (their rows in the batch, source ids, destination ids)."""
    edges = {}
    for et in EDGE_TYPES:
        rows = edge_groups[et][b]
        ei = edge_index[et][:, rows]
        s_ids, d_ids = ids[et[0]], ids[et[2]]
        s_off, d_off = int(ptr[et[0]][b]), int(ptr[et[2]][b])
        edges[et] = (
            rows,
            tuple([s_ids[i] for i in (ei[0] - s_off).tolist()]),
            tuple([d_ids[i] for i in (ei[1] - d_off).tolist()]),
        )
    return edges


def _layer_attention(
    objects: dict, types: dict, b: int, ids: dict, ptr: dict, edges: dict, columns: dict
) -> LayerAttention:
    """Graph `b`'s share of one layer's attention (batch arrays `objects` per edge type, `types` per node
    type), keyed by stable ids; `edges` from `_graph_edges`."""
    weights = {
        et[1]: EdgeWeights(sources, destinations, objects[et][rows] if len(rows) else np.zeros(0, np.float32))
        for et, (rows, sources, destinations) in edges.items()
    }
    per_type = {
        nt: TypeWeights(tuple(ids[nt]), columns[nt], w[int(ptr[nt][b]) : int(ptr[nt][b + 1])])
        for nt, w in types.items()
    }
    return LayerAttention(weights, per_type)
