"""Augmentation of batched training heterographs: horizontal flips (the agent frame mirrored about its +y
axis) and perception errors (lane and agent dropout, history noise), with the behaviour-cloning labels
following what is left."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch_geometric.data import HeteroData

from xhgp.graph_schema import (
    AGENT_SHAPE,
    FOCAL_INDEX,
    LANE,
    LANE_SHAPE,
    NODE_TYPES,
    PEDESTRIAN,
    PROX,
    SUCC,
    VEHICLE,
)
from xhgp.model.lane_gaps import bridge_lane_gaps


def flip_horizontal(
    batch: HeteroData, probability: float, generator: torch.Generator, pairs: int | None = None
) -> HeteroData:
    """Mirror each graph with `probability`: negate x, lane yaw and yaw rate, and the futures' x (the focal
    agent's and, where a graph has them, the other agents'). With `pairs` (a batch of P factual graphs then
    their P counterfactuals), graphs i and P + i are mirrored together, one draw each pair. Returns a copy."""
    out = batch.clone()
    if pairs is None:
        flip = torch.rand(int(out.num_graphs), generator=generator) < probability
    else:
        if int(out.num_graphs) != 2 * pairs:
            raise ValueError(f"{int(out.num_graphs)} graphs for {pairs} pairs")
        flip = (torch.rand(pairs, generator=generator) < probability).repeat(2)
    if not flip.any():
        return out
    lanes = out[LANE].x.view(-1, *LANE_SHAPE).clone()
    sel = flip[out[LANE].batch]
    lanes[sel, :, 0] *= -1  # x
    lanes[sel, :, 2] *= -1  # yaw (0 along +y, positive left)
    out[LANE].x = lanes.view(out[LANE].x.shape)
    for nt in (VEHICLE, PEDESTRIAN):
        seq = out[nt].x.view(-1, *AGENT_SHAPE).clone()
        sel = flip[out[nt].batch]
        seq[sel, :, 0] *= -1  # x
        seq[sel, :, 4] *= -1  # yaw rate
        out[nt].x = seq.view(out[nt].x.shape)
        if "future" in out[nt]:  # the agents' known futures (counterfactual samples), [N, 12, 2]
            future = out[nt].future.clone()
            future[sel, :, 0] *= -1
            out[nt].future = future
            heading = out[nt].future_heading.clone()
            heading[sel] *= -1
            out[nt].future_heading = heading
    y = out.y.clone()
    y[flip, :, 0] *= -1
    out.y = y
    return out


@dataclass(frozen=True)
class PerceptionAugmentation:
    """What a perception stack gets wrong, simulated on training graphs (all off by default). Each
    probability is per graph; the recorded future stays the label. Lane dropout removes lane nodes as the
    DSL's `lane_recall` does and agent dropout removes whole agents (their edges go with them); agent frame
    dropout masks history frames of every other agent as the DSL's `agent_recall` masks those within 20 m
    (a missed frame is zero and unmasked, an agent with no frame left is gone); history noise moves the other agents' past
    positions as `history_noise` does. Masking and noise keep the edges of the true positions."""

    lane_dropout: float = (
        0.0  # a graph loses lane nodes, each kept with a recall drawn from [lane_recall_min, 1]
    )
    lane_recall_min: float = 0.5
    path_node_dropout: float = 0.0  # one node of the recorded path, not its first, is dropped
    agent_dropout: float = (
        0.0  # a graph loses agents (never the focal one), each kept with [agent_recall_min, 1]
    )
    agent_recall_min: float = 0.0
    # whether agent dropout also hides agents of re-simulated counterfactual graphs, whose label is the
    # simulated reaction to those agents (a stopped car dropped from perception would teach stopping for
    # nothing); factual graphs keep their recorded future either way
    agent_dropout_on_counterfactuals: bool = True
    history_noise: float = 0.0  # the other agents' past positions get Gaussian noise of history_noise_std_m
    history_noise_std_m: float = 0.3
    # a graph's other agents lose history frames, each frame kept with a recall drawn from
    # [agent_frame_recall_min, 1] (what the agent-recall sweep of Table 3 does at test time); on spared
    # counterfactual graphs (agent_dropout_on_counterfactuals false) no agent loses its most recent frame
    agent_frame_dropout: float = 0.0
    agent_frame_recall_min: float = 0.2

    def __post_init__(self) -> None:
        for name in (
            "lane_dropout",
            "lane_recall_min",
            "path_node_dropout",
            "agent_dropout",
            "agent_recall_min",
            "history_noise",
            "agent_frame_dropout",
            "agent_frame_recall_min",
        ):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be between 0 and 1, found {getattr(self, name)}")
        if self.history_noise_std_m < 0:
            raise ValueError(f"history_noise_std_m must be >= 0, found {self.history_noise_std_m}")

    @property
    def active(self) -> bool:
        return any(
            (
                self.lane_dropout,
                self.path_node_dropout,
                self.agent_dropout,
                self.history_noise,
                self.agent_frame_dropout,
            )
        )


def recorded_paths(batch: HeteroData) -> list[list[tuple[int, int | None, int | None]]]:
    """Each graph's behaviour-cloning path as [(lane node, relation of the edge into it: 0 succ / 1 prox,
    that edge's index)], in walking order (batch-global indices; the first node has no edge into it)."""
    out_edge: dict[int, tuple[int, int, int]] = {}
    entered: set[int] = set()
    for r, et in enumerate((SUCC, PROX)):
        ei = batch[et].edge_index
        for e in torch.nonzero(batch[et].visited)[:, 0].tolist():
            s, d = int(ei[0, e]), int(ei[1, e])
            out_edge[s] = (d, r, e)
            entered.add(d)
    goals = torch.nonzero(batch[LANE].goal)[:, 0].tolist()
    starts = sorted(({*out_edge} | set(goals)) - entered)
    paths: list[list] = [[] for _ in range(int(batch.num_graphs))]
    owner = batch[LANE].batch
    for start in starts:
        path, node = [(start, None, None)], start
        while node in out_edge and len(path) <= len(out_edge):
            node, r, e = out_edge[node]
            path.append((node, r, e))
        paths[int(owner[start])] = path
    return paths


def _truncate_at_the_first_gap(batch: HeteroData, paths: list, keep_lane: torch.Tensor) -> None:
    """The behaviour-cloning target on a lane graph with holes: the recorded path as far as the perceived
    lanes carry it. The walked edges from the first dropped node on are no longer walked, and the goal moves
    to the last node before it (the policy learns to stop where the visible path ends; the recorded future
    stays the trajectory label, so the decoder learns to go on). A path whose first node is dropped has no
    target (such a graph adds nothing to the behaviour-cloning loss)."""
    visited = (batch[SUCC].visited, batch[PROX].visited)
    for path in paths:
        cut = next((i for i, (node, _, _) in enumerate(path) if not keep_lane[node]), None)
        if cut is None:
            continue
        for _, r, e in path[max(cut, 1) :]:
            visited[r][e] = False
        batch[LANE].goal[path[-1][0]] = False
        if cut > 0:
            batch[LANE].goal[path[cut - 1][0]] = True


def _per_graph(probability: float, n: int, generator: torch.Generator) -> torch.Tensor:
    return torch.rand(n, generator=generator) < probability


def _graph_recalls(recall_min: float, n: int, generator: torch.Generator) -> torch.Tensor:
    """[n] one recall per graph, uniform in [recall_min, 1]."""
    return recall_min + (1.0 - recall_min) * torch.rand(n, generator=generator)


def _other_agents(batch: HeteroData, focal: torch.Tensor) -> tuple[tuple[str, torch.Tensor], ...]:
    """(node type, [N] bool: not a focal agent) for the vehicles and the pedestrians of `batch`."""
    return (
        (VEHICLE, ~focal),
        (PEDESTRIAN, torch.ones_like(batch[PEDESTRIAN].batch, dtype=torch.bool)),
    )


def _keep_nodes(
    owner: torch.Tensor, chosen: torch.Tensor, recall_min: float, generator: torch.Generator
) -> torch.Tensor:
    """[N] keep mask: nodes of unchosen graphs stay; in a chosen graph each is kept with its graph's recall."""
    recall = _graph_recalls(recall_min, chosen.numel(), generator)
    kept = torch.rand(owner.numel(), generator=generator) < recall[owner]
    return kept | ~chosen[owner]


def _drop_agent_frames(
    batch: HeteroData,
    aug: PerceptionAugmentation,
    spared: torch.Tensor,
    focal: torch.Tensor,
    keep: dict[str, torch.Tensor],
    generator: torch.Generator,
) -> None:
    """In place: in each chosen graph, every other agent's observed frames are kept with that graph's recall;
    a missed frame's features become zero and its mask false; an agent left without frames is marked gone in
    `keep` unless its graph is `spared` [graphs], where it keeps its most recent frame."""
    graphs = spared.numel()
    chosen = _per_graph(aug.agent_frame_dropout, graphs, generator)
    recall = _graph_recalls(aug.agent_frame_recall_min, graphs, generator)
    for nt, others in _other_agents(batch, focal):
        owner = batch[nt].batch
        seen = batch[nt].mask.bool()  # [N, frames]
        hit = chosen[owner] & others & seen.any(dim=1)
        draw = torch.rand(seen.shape, generator=generator) < recall[owner][:, None]
        kept = torch.where(hit[:, None], seen & draw, seen)
        emptied = hit & ~kept.any(dim=1)
        frames = torch.arange(1, seen.shape[1] + 1)
        most_recent = (seen * frames).argmax(dim=1)
        rescued = emptied & spared[owner]
        kept[rescued, most_recent[rescued]] = True
        seq = batch[nt].x.view(-1, *AGENT_SHAPE) * kept[..., None]
        batch[nt].x = seq.view(batch[nt].x.shape)
        batch[nt].mask = kept.to(batch[nt].mask.dtype)
        keep[nt] = keep[nt] & ~(emptied & ~rescued)


def _walk_across_bridges(batch: HeteroData, paths: list, keep_lane: torch.Tensor) -> None:
    """The behaviour-cloning target on a bridged lane graph (`lane_gaps.bridge_lane_gaps`, after the lanes
    were dropped; `paths` and `keep_lane` in the indices before): where the bridge from the last node before
    a gap lands on the recorded path's next perceived node, the path walks the bridge and goes on along its
    own edges to the next gap; the goal moves to where it ends. In place."""
    new_index = torch.cumsum(keep_lane.long(), 0) - 1
    edge_of: dict[tuple[int, int], tuple[int, int]] = {}
    for r, et in enumerate((SUCC, PROX)):
        for e, (s, d) in enumerate(batch[et].edge_index.T.tolist()):
            edge_of.setdefault((s, d), (r, e))
    visited = (batch[SUCC].visited, batch[PROX].visited)
    for path in paths:
        nodes = [node for node, _, _ in path]
        if not nodes or not keep_lane[nodes[0]] or bool(keep_lane[nodes].all()):
            continue  # no target left, or nothing lost
        at = 0
        while True:
            ahead = next((j for j in range(at + 1, len(nodes)) if keep_lane[nodes[j]]), None)
            if ahead is None:
                break
            link = edge_of.get((int(new_index[nodes[at]]), int(new_index[nodes[ahead]])))
            if link is None:
                break
            visited[link[0]][link[1]] = True
            at = ahead
        batch[LANE].goal[new_index[[n for n in nodes if keep_lane[n]]]] = False
        batch[LANE].goal[new_index[nodes[at]]] = True


def augment_perception(
    batch: HeteroData,
    aug: PerceptionAugmentation,
    generator: torch.Generator,
    bridge_gaps_m: float = 0.0,
    bridge_turns: bool = False,
) -> HeteroData:
    """A copy of a training batch with lane nodes and agents dropped and histories made noisy per `aug`,
    its behaviour-cloning labels following the lanes that are left (`_truncate_at_the_first_gap`). The
    focal agent (vehicle 0 of each graph) is never dropped and keeps its own history. With `bridge_gaps_m`
    (the model's `bridge_lane_gaps_m`, `bridge_turns` its `bridge_lost_turns`) the gaps are bridged as at
    inference and the labels walk the bridges
    that carry the recorded path (`_walk_across_bridges`). With nothing asked, the batch itself."""
    if not aug.active:
        return bridge_lane_gaps(batch, bridge_gaps_m, bridge_turns) if bridge_gaps_m > 0 else batch
    out = batch.clone()
    graphs = int(out.num_graphs)
    lane_owner = out[LANE].batch
    keep_lane = _keep_nodes(
        lane_owner, _per_graph(aug.lane_dropout, graphs, generator), aug.lane_recall_min, generator
    )
    paths = recorded_paths(out)
    for g in torch.nonzero(_per_graph(aug.path_node_dropout, graphs, generator))[:, 0].tolist():
        if len(paths[g]) > 1:
            node = paths[g][1 + int(torch.randint(len(paths[g]) - 1, (1,), generator=generator))][0]
            keep_lane[node] = False
    _truncate_at_the_first_gap(out, paths, keep_lane)
    veh_owner = out[VEHICLE].batch
    focal = torch.zeros_like(veh_owner, dtype=torch.bool)
    focal[out[VEHICLE].ptr[:-1] + FOCAL_INDEX] = True
    spared = (
        out.counterfactual.bool()
        if not aug.agent_dropout_on_counterfactuals and "counterfactual" in out
        else torch.zeros(graphs, dtype=torch.bool)
    )
    agents_chosen = _per_graph(aug.agent_dropout, graphs, generator) & ~spared
    keep = {
        LANE: keep_lane,
        VEHICLE: _keep_nodes(veh_owner, agents_chosen, aug.agent_recall_min, generator) | focal,
        PEDESTRIAN: _keep_nodes(out[PEDESTRIAN].batch, agents_chosen, aug.agent_recall_min, generator),
    }
    if aug.history_noise > 0:
        noisy = _per_graph(aug.history_noise, graphs, generator)
        for nt, others in _other_agents(out, focal):
            seq = out[nt].x.view(-1, *AGENT_SHAPE).clone()
            moved = (noisy[out[nt].batch] & others)[:, None] & out[nt].mask.bool()  # [N, frames]
            noise = torch.randn((*seq.shape[:2], 2), generator=generator) * aug.history_noise_std_m
            seq[..., :2] = torch.where(moved[..., None], seq[..., :2] + noise, seq[..., :2])
            out[nt].x = seq.view(out[nt].x.shape)
    if aug.agent_frame_dropout > 0:
        _drop_agent_frames(out, aug, spared, focal, keep, generator)
    for nt in NODE_TYPES:
        if "ptr" in out[nt]:
            del out[nt].ptr  # not a node attribute: subgraph must not index it
    out = out.subgraph(keep)
    for nt in NODE_TYPES:
        counts = torch.bincount(out[nt].batch, minlength=graphs)
        out[nt].ptr = torch.cat([counts.new_zeros(1), counts.cumsum(0)])
    if bridge_gaps_m > 0:
        out = bridge_lane_gaps(out, bridge_gaps_m, bridge_turns)
        _walk_across_bridges(out, paths, keep_lane)
    return out
