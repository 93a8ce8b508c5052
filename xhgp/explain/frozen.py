"""One sample's prediction as a differentiable function of per-edge weights, the decoder held fixed.

An explanation asks how the prediction changes when edges are weighed down. Resampling traversals, latents
and clusters at every step would make that question noisy and the answer non-differentiable, so
`FrozenSample` runs the model once on the full graph, keeps its sampled traversals, latents and mode
assignment, and afterwards recomputes only what edge weights can change: the encoders' messages, the policy,
the path attention and the decoder on the kept traversals, and the modes as means of the kept clusters.

`replicas` copies of the graph can be evaluated in one forward, each with its own edge weights (restarts of
an optimisation, the steps of Integrated Gradients).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import torch
from torch_geometric.data import HeteroData

from xhgp.data.scene import Scene
from xhgp.graph import node_ids
from xhgp.graph_batch import batch_graphs
from xhgp.graph_schema import EDGE_TYPES, LANE, PROX, SUCC
from xhgp.inference.predict import ForwardPass, InferenceInput, predict_samples
from xhgp.inference.prediction import Prediction
from xhgp.model.kmeans import modes_of_assignment
from xhgp.model.sampler import UniqueTraversals
from xhgp.model.xhgp import XHGP


@dataclass(frozen=True, eq=False)
class Replicas:
    """`count` copies of one graph batched for one forward, with the kept traversals, latents and mode
    assignment of each copy (only the samples of one mode when `mode` is set: a trajectory target reads one
    mode, which is the mean of its own samples, so the rest need not be decoded)."""

    count: int
    batch: HeteroData
    paths: UniqueTraversals
    latents: torch.Tensor  # [count * S', latent]
    assignment: torch.Tensor  # [count, S']
    samples: int  # S'
    mode: int | None
    nodes: tuple  # the GRU encodings of every copy (`XHGP.encode_nodes`)


@dataclass(frozen=True, eq=False)
class FrozenSample:
    """The fixed parts of one sample's prediction. modes [K, 12, 2] and probabilities [K] are the full-graph
    prediction (exactly `predict_samples`' for the same seed); `order` ranks the modes by probability
    (order[0] is the most probable)."""

    model: XHGP
    scene: Scene
    graph: HeteroData
    seed: int
    samples: int
    paths: UniqueTraversals
    latents: torch.Tensor  # [S, latent]
    assignment: torch.Tensor  # [1, S]
    modes: torch.Tensor
    probabilities: torch.Tensor
    order: torch.Tensor
    path_weights: torch.Tensor  # [U, T]
    attention: list[dict]
    edge_log_p: torch.Tensor
    goal_log_p: torch.Tensor
    nodes: tuple  # `XHGP.encode_nodes` of the graph: the encoders before any message passing
    prediction: Prediction | None = None  # the typed prediction of the same forward (`predict_samples`')

    @classmethod
    def of(
        cls,
        model: XHGP,
        scene: Scene,
        graph: HeteroData,
        seed: int = 0,
        samples: int | None = None,
        stream: str | None = None,
    ) -> FrozenSample:
        """Run the model once through `predict_samples` (its own number of samples unless given) with the
        sample's random stream (keyed by `stream`, default the Scene's token: an edited copy passes its factual
        sample's token); `prediction` is that forward's Prediction."""
        scene, graph = model.prepared(scene, graph)  # the explanations perturb the sample the model read
        forwards: list[ForwardPass] = []
        prediction = predict_samples(
            model, [InferenceInput(scene, graph, stream)], seed, samples, batch_size=1, forwards=forwards
        )[0]
        out = forwards[0].output
        probs = out.probabilities[0]
        order = torch.argsort(-probs, stable=True)
        return cls(
            model,
            scene,
            graph,
            seed,
            int(out.traversals.shape[1]),
            out.paths,
            out.latents,
            out.assignment,
            out.modes[0],
            probs,
            order,
            out.path_weights,
            out.attention,
            out.edge_log_p,
            out.goal_log_p,
            out.nodes,
            prediction,
        )

    @property
    def edge_counts(self) -> dict[tuple, int]:
        """{edge type: number of edges} of the frozen graph."""
        return {et: int(self.graph[et].edge_index.shape[1]) for et in EDGE_TYPES}

    def replicate(self, count: int, mode: int | None = None) -> Replicas:
        """`count` copies of the graph, with the kept traversals, latents and assignment (of `mode` only)."""
        batch = batch_graphs([self.graph] * count)
        p = self.paths
        keep = torch.arange(self.samples) if mode is None else torch.nonzero(self.assignment[0] == mode)[:, 0]
        used, inverse = torch.unique(p.inverse[0, keep], return_inverse=True)
        n_lanes, u = self.graph[LANE].num_nodes, used.numel()
        seq = p.sequences[used].repeat(count, 1)
        offsets = (torch.arange(count) * n_lanes).repeat_interleave(u)[:, None]
        seq = torch.where(seq >= 0, seq + offsets, seq)
        inverse = inverse[None].repeat(count, 1) + (torch.arange(count) * u)[:, None]
        paths = UniqueTraversals(
            seq, torch.arange(count).repeat_interleave(u), p.counts[used].repeat(count), inverse
        )
        assignment = self.assignment[:, keep].repeat(count, 1)
        enc, target = self.nodes
        nodes = ({nt: v.repeat(count, 1) for nt, v in enc.items()}, target.repeat(count, 1))
        return Replicas(
            count,
            batch,
            paths,
            self.latents[keep].repeat(count, 1),
            assignment,
            int(keep.numel()),
            mode,
            nodes,
        )

    def forward(
        self,
        edge_weight: dict | None = None,
        replicas: Replicas | int = 1,
        decode: bool = True,
        policy: bool = True,
    ) -> tuple[torch.Tensor | None, torch.Tensor | None, torch.Tensor | None]:
        """(modes [R, K, 12, 2] - [R, 1, 12, 2], the one mode, for `Replicas` of one mode; None without
        `decode` -, the policy's edge log-probabilities [R, E_policy] and goal log-probabilities [R, N_lanes],
        None without `policy`) with the given per-edge weights ([R * E_t] per edge type, replica-major)."""
        r = replicas if isinstance(replicas, Replicas) else self.replicate(replicas)
        e = self.model.encode_batch(r.batch, edge_weight, r.nodes, policy)
        edge_log_p = goal_log_p = None
        if policy:
            succ = (
                self.edge_counts[SUCC] * r.count
            )  # the policy's edges: every copy's succ, then every copy's prox
            edge_log_p = torch.cat(
                [e.edge_log_p[:succ].view(r.count, -1), e.edge_log_p[succ:].view(r.count, -1)], 1
            )
            goal_log_p = e.goal_log_p.view(r.count, -1)
        if not decode:
            return None, edge_log_p, goal_log_p
        traj, _ = self.model.decode(e, r.paths, r.latents, r.samples)
        if r.mode is not None:
            return traj.mean(1, keepdim=True), edge_log_p, goal_log_p
        modes, _ = modes_of_assignment(traj, r.assignment, self.model.config.modes)
        return modes, edge_log_p, goal_log_p

    def target_mode(self, name: str) -> int:
        """Which mode a target explains: `best` (the most probable), `mode:K` (the K-th most probable, 1-based),
        `minade` (the one closest to the recorded future)."""
        if name in ("best", "route") or name.startswith("route:"):
            return int(self.order[0])
        if name.startswith("mode:"):
            k = int(name.split(":", 1)[1])
            if not 1 <= k <= len(self.order):
                raise ValueError(f"mode:{k}: there are {len(self.order)} modes")
            mode = int(self.order[k - 1])
            if not bool((self.assignment[0] == mode).any()):
                raise ValueError(
                    f"mode:{k}: no sample fell into that mode (probability 0), nothing to explain"
                )
            return mode
        if name == "minade":
            future = torch.as_tensor(self.scene.focal.future, dtype=self.modes.dtype)
            return int((self.modes - future).norm(dim=-1).mean(-1).argmin())
        raise ValueError(f"unknown target {name!r}: best, mode:K, minade or route:LANE")

    def route(self, lane: str | None) -> tuple[torch.Tensor, int | None]:
        """The most sampled traversal (through `lane`, a lane token or node key, when given) as the policy
        terms whose log-probabilities a `route:` target sums: (indices into the policy's edges [n], the lane
        node where it chose to stop, None when it ran to the step limit)."""
        ids = node_ids(self.scene)[LANE]
        src, dst = torch.cat([self.graph[SUCC].edge_index, self.graph[PROX].edge_index], 1)
        lookup = {(int(s), int(d)): i for i, (s, d) in enumerate(zip(src, dst, strict=True))}
        order = torch.argsort(-self.paths.counts, stable=True)
        for row in order:
            seq = [int(n) for n in self.paths.sequences[row] if n >= 0]
            keys = [ids[n] for n in seq]
            if lane is None or any(k == lane or k.split(":")[0] == lane for k in keys):
                edges = [lookup[(a, b)] for a, b in itertools.pairwise(seq) if (a, b) in lookup]
                stop = seq[-1] if seq and len(seq) < self.model.config.max_steps else None
                return torch.tensor(edges, dtype=torch.long), stop
        raise ValueError(f"route:{lane}: no sampled traversal passes that lane")
