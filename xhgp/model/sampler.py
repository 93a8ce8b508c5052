"""Sampling lane-graph traversals from the policy with per-sample random streams, de-duplicated with counts."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from xhgp.model.streams import SampleStreams, categorical, last_positive


def option_table(
    num_nodes: int, edges: torch.Tensor, edge_log_p: torch.Tensor, goal_log_p: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per node, its options padded to the largest out-degree + 1: destinations [N, D+1] (-1 = goal) and
    probabilities [N, D+1] (0 for padding)."""
    src, dst = (
        edges.cpu()
    )  # the discrete sampling runs on the CPU with a CPU generator, whatever the model's device
    degree = (
        torch.bincount(src, minlength=num_nodes) if src.numel() else torch.zeros(num_nodes, dtype=torch.long)
    )
    width = int(degree.max()) + 1 if num_nodes else 1
    dest = torch.full((num_nodes, width), -2, dtype=torch.long)
    prob = torch.zeros(num_nodes, width)
    order = torch.argsort(src, stable=True)
    slot = torch.arange(src.numel()) - torch.repeat_interleave(torch.cumsum(degree, 0) - degree, degree)
    dest[src[order], slot] = dst[order]
    prob[src[order], slot] = edge_log_p.detach().cpu()[order].exp()
    dest[:, -1] = -1
    prob[:, -1] = goal_log_p.detach().cpu().exp()
    return dest, prob


def start_nodes(init_mask: torch.Tensor, lane_batch: torch.Tensor, num_graphs: int) -> torch.Tensor:
    """[N] bool: the lane nodes a traversal may start on - each graph's `init` nodes (init_mask [N] bool), or
    its first node where it has none; lane_batch [N] each node's graph, sorted."""
    has_init = torch.zeros(num_graphs, dtype=torch.bool, device=init_mask.device)
    has_init[lane_batch[init_mask]] = True
    has_start = torch.bincount(lane_batch, minlength=num_graphs) > 0
    is_start = init_mask.clone()
    fallback = torch.nonzero(has_start & ~has_init).flatten()  # graphs that start on their first node
    is_start[torch.searchsorted(lane_batch, fallback)] = True
    return is_start


def sample_traversals(
    init_mask: torch.Tensor,
    lane_batch: torch.Tensor,
    num_graphs: int,
    dest: torch.Tensor,
    prob: torch.Tensor,
    samples: int,
    max_steps: int,
    streams: SampleStreams,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample `samples` traversals per graph, all graphs of the batch at once (lane nodes are grouped by graph,
    as PyG batches them). Returns sequences [B, S, max_steps] of node indices (-1 after the goal), and which
    graphs could start anywhere [B] (graphs without lane nodes cannot).

    A traversal starts on one of its graph's `init` nodes, uniformly (on the graph's first node when it has
    none), then takes one policy step at a time until it picks the goal option or runs out of steps. Graph b's
    uniforms come from `streams` row b ([S] for the starts, [S, max_steps] for the steps, drawn whether or not
    a traversal is still walking), so its traversals do not depend on the other graphs of the batch."""
    init_mask, lane_batch = init_mask.cpu(), lane_batch.cpu()
    has_start = torch.bincount(lane_batch, minlength=num_graphs) > 0
    starts = torch.nonzero(start_nodes(init_mask, lane_batch, num_graphs)).flatten()  # grouped by graph
    count = torch.bincount(lane_batch[starts], minlength=num_graphs)
    offset = torch.cumsum(count, 0) - count
    draw = streams.uniform(samples)  # [B, S]
    steps = streams.uniform(samples, max_steps).view(num_graphs * samples, max_steps)
    pick = offset[:, None] + torch.minimum((draw * count[:, None]).long(), (count - 1)[:, None])

    seq = torch.full((num_graphs * samples, max_steps), -1, dtype=torch.long)
    walking = torch.nonzero(has_start.repeat_interleave(samples)).flatten()  # samples not at their goal yet
    current = starts[pick.flatten()[walking]]
    last = last_positive(prob)  # per node, once: each step's draw needs it for the nodes it is on
    for t in range(max_steps):
        if walking.numel() == 0:
            break
        seq[walking, t] = current
        choice = categorical(prob[current], steps[walking, t], last[current])
        nxt = dest[current, choice]
        going_on = torch.nonzero(nxt >= 0).squeeze(1)
        walking, current = walking[going_on], nxt[going_on]
    return seq.view(num_graphs, samples, max_steps), has_start


@dataclass(frozen=True)
class UniqueTraversals:
    """The distinct traversals of a batch. sequences [U, T] node indices (-1 padding), graph [U] the graph of
    each, counts [U] how many samples took it, inverse [B, S] the row of each sample's traversal."""

    sequences: torch.Tensor
    graph: torch.Tensor
    counts: torch.Tensor
    inverse: torch.Tensor

    def of_graph(self, b: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(sequences [U_b, T], counts [U_b]) of graph b."""
        mine = self.graph == b
        return self.sequences[mine], self.counts[mine]


def _sort_keys(rows: torch.Tensor) -> list[torch.Tensor]:
    """Rows of integers >= -1 ([N, C]) as int64 keys, each packing consecutive columns most significant
    first in at most 62 bits: the rows' lexicographic order is that of their key tuples, with fewer
    columns to sort by."""
    shifted = rows + 1
    bits = max(int(shifted.max()).bit_length(), 1) if shifted.numel() else 1
    per_key = max(62 // bits, 1)
    keys = []
    for start in range(0, rows.shape[1], per_key):
        columns = shifted[:, start : start + per_key]
        # disjoint bit fields: their sum is their bitwise or
        offsets = torch.arange(columns.shape[1] - 1, -1, -1, device=rows.device) * bits
        keys.append((columns << offsets).sum(1))
    return keys


def unique_traversals(seq: torch.Tensor) -> UniqueTraversals:
    """De-duplicate the traversals of every graph of a batch in one pass. seq: [B, S, T].

    Rows are sorted lexicographically by (graph, node at step 0, step 1, ...) with one stable argsort per
    key of packed columns (`_sort_keys`), which is much faster on the CPU than `torch.unique(dim=0)`; the
    result is the same."""
    b, s, _ = seq.shape
    keyed = torch.cat([torch.arange(b).repeat_interleave(s)[:, None], seq.reshape(b * s, -1)], 1)
    keys = _sort_keys(keyed)
    order = torch.arange(keyed.shape[0])
    for key in reversed(keys):
        order = order[torch.argsort(key[order], stable=True)]
    ordered = keyed[order]
    packed = torch.stack([key[order] for key in keys], 1)
    starts_group = torch.ones(len(order), dtype=torch.bool)
    starts_group[1:] = (packed[1:] != packed[:-1]).any(1)
    group = torch.cumsum(starts_group, 0) - 1
    inverse = torch.empty_like(group)
    inverse[order] = group
    uniq = ordered[starts_group]
    return UniqueTraversals(uniq[:, 1:], uniq[:, 0], torch.bincount(group), inverse.view(b, s))
