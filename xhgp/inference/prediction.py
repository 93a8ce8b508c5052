"""`Prediction`: what the model says about one sample, typed, in stable ids and the Scene's frames.

Stable ids: a lane node is `lane_token:piece` (`LaneNode.key`), an agent its instance token (the focal
agent's own token; an inserted agent the id its scenario file gives it). Graph indices never leave a forward
pass, so a factual and a counterfactual prediction can be compared node by node and edge by edge even when
edits renumber the graph.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xhgp.data.scene import LaneNode


@dataclass(frozen=True, eq=False)
class EdgeWeights:
    """Object-level attention of one relation in one layer: edge e goes sources[e] -> destinations[e] with
    weight weights[e] (float32; the weights into one destination sum to 1)."""

    sources: tuple[str, ...]
    destinations: tuple[str, ...]
    weights: np.ndarray

    def into(self, node: str) -> dict[str, float]:
        """{source id: weight} of the edges into `node`."""
        return {
            s: float(w)
            for s, d, w in zip(self.sources, self.destinations, self.weights, strict=True)
            if d == node
        }


@dataclass(frozen=True, eq=False)
class TypeWeights:
    """Type-level attention of one node type in one layer: weights [N, 1 + R] (float32, rows sum to 1) over
    `columns` ("self", then the incoming relations), one row per node of `nodes`."""

    nodes: tuple[str, ...]
    columns: tuple[str, ...]
    weights: np.ndarray

    def of(self, node: str) -> dict[str, float]:
        """{column: weight} of one node."""
        row = self.weights[self.nodes.index(node)]
        return {c: float(w) for c, w in zip(self.columns, row, strict=True)}


@dataclass(frozen=True, eq=False)
class LayerAttention:
    """One heterogeneous attention layer's weights: `edges` by relation name, `types` by node type."""

    edges: dict[str, EdgeWeights]
    types: dict[str, TypeWeights]


@dataclass(frozen=True)
class ModeLeader:
    """The agent in the way of one mode (the car-following decoder): `agent` its stable id, `share` the
    fraction of the mode's sampled trajectories whose path it blocks, `gap_m` their mean bumper gap along the
    path now (m), `speed_mps` its speed along the path (m/s); `acceleration_mps2` the speed change the model
    predicts for it (m/s^2, 0 when leaders keep their speed); `binding_agent` the agent those trajectories
    brake for as well, when it is another (a model that follows the binding agent, `model.follow`);
    `queue_agent` the vehicle standing at the end of the first agent's queue that they stay behind, when it is
    another (`model.follow: queue`); `walker_agent` the pedestrian walking across beyond the leader that the
    leader waits for (`model.leader_sees_walkers` or `leader_waits_for_walkers`), when there is one."""

    agent: str
    share: float
    gap_m: float
    speed_mps: float
    acceleration_mps2: float = 0.0
    binding_agent: str | None = None
    queue_agent: str | None = None
    walker_agent: str | None = None


@dataclass(frozen=True, eq=False)
class Prediction:
    """One sample's prediction.

    token: the prediction token `instance_sample`; seed: the run seed (the random stream is derived from
    (seed, stream key), the stream key being the token unless the caller chose another).
    modes: [K, 12, 2] float32, agent frame, metres; modes_global: [K, 12, 2] float64, global metres.
    probabilities: [K], the fraction of the `samples` sampled trajectories in each mode's cluster.
    traversals: the distinct sampled lane-node sequences (lane keys) with how many samples took each, most
        taken first.
    start_nodes: the lane keys traversals could start on.
    edge_probabilities: {(source key, destination key): policy probability} over succ and prox edges.
    goal_probabilities: {lane key: the policy's probability of stopping at that node}.
    attention: one `LayerAttention` per layer.
    bc_loss: -log-likelihood of the Scene's recorded traversal under the policy (its edges and goal).
    mode_leaders: per mode (in the modes' order), the agent in the way of most of its samples, None where
        most have none; empty for a model without a car-following decoder.
    filled_lanes: the lane nodes the model's lane rules added to the Scene before reading it
        (`fill_lane_gaps`: keys `gap:...`, poses agent frame), empty for every other model.
    """

    token: str
    seed: int
    modes: np.ndarray
    modes_global: np.ndarray
    probabilities: np.ndarray
    samples: int
    traversals: tuple[tuple[tuple[str, ...], int], ...]
    start_nodes: tuple[str, ...]
    edge_probabilities: dict[tuple[str, str], float]
    goal_probabilities: dict[str, float]
    attention: tuple[LayerAttention, ...]
    bc_loss: float
    mode_leaders: tuple[ModeLeader | None, ...] = ()
    filled_lanes: tuple[LaneNode, ...] = ()

    @classmethod
    def of_modes(
        cls, token: str, seed: int, modes: np.ndarray, modes_global: np.ndarray, probabilities: np.ndarray
    ) -> Prediction:
        """A prediction of modes and probabilities only (a model without lane-graph traversals or attention):
        no traversals, no policy, no attention, BC loss NaN; `samples` is the number of modes."""
        return cls(
            token,
            seed,
            np.asarray(modes, np.float32),
            np.asarray(modes_global, np.float64),
            np.asarray(probabilities, np.float32),
            len(probabilities),
            (),
            (),
            {},
            {},
            (),
            float("nan"),
        )

    def ranked(self) -> tuple[np.ndarray, np.ndarray]:
        """(modes [K, 12, 2], probabilities [K]) from the most to the least probable (stable order)."""
        order = np.argsort(-self.probabilities, kind="stable")
        return self.modes[order], self.probabilities[order]
