"""Pairs of a factual training sample and one of its re-simulated counterfactuals, for the paired loss.

A counterfactual sample of `xhgp cf training-data` is packed under `variant|sample_token`; its factual
sample is the train split's graph of `sample_token`. A pair batch holds P factual graphs, then their P
counterfactuals in the same order (`xhgp.model.paired_loss`), each with agent futures so the two kinds
batch (a factual graph's are unknown: NaN).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import torch
from torch_geometric.data import Batch, HeteroData

from xhgp.packed_batches import PackedBatcher, PackedSource
from xhgp.packed_graphs import PackedSplit

SEPARATOR = "|"  # runner.studies.training_data packs a counterfactual as variant|sample_token


class CounterfactualPairs(torch.utils.data.Dataset):
    """(factual graph, counterfactual graph) for every counterfactual whose factual sample is in `factual`."""

    def __init__(self, factual: PackedSplit, counterfactuals: Sequence[PackedSplit]) -> None:
        index_of = {token: i for i, token in enumerate(factual.tokens)}
        self.factual = factual
        self.counterfactuals = list(counterfactuals)
        self.pairs: list[tuple[int, int, int]] = []  # (factual index, counterfactual split, its index)
        for s, split in enumerate(self.counterfactuals):
            for j, token in enumerate(split.tokens):
                sample = token.split(SEPARATOR, 1)[-1]
                if sample in index_of:
                    self.pairs.append((index_of[sample], s, j))

        self.batcher = PackedBatcher(
            [PackedSource(factual, with_futures=True)]
            + [PackedSource(split, with_futures=True) for split in self.counterfactuals]
        )

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, i: int) -> tuple[HeteroData, HeteroData]:
        f, s, j = self.pairs[i]
        sources = self.batcher.sources
        return sources[0].graph(f), sources[1 + s].graph(j)

    def batch(self, pairs: Sequence[int]) -> Batch:
        """One batch of the pairs `pairs`: the P factual graphs, then the P counterfactuals (graph-level
        `pairs` = P), as PyG collates their graphs."""
        chosen = [self.pairs[i] for i in pairs]
        batch = self.batcher.batch([(0, f) for f, _, _ in chosen] + [(1 + s, j) for _, s, j in chosen])
        batch.pairs = len(chosen)
        return batch


def endless_pairs(data: CounterfactualPairs, pairs_per_step: int, seed: int) -> Iterator[Batch]:
    """Pair batches for ever, reshuffled by a seeded generator at every pass."""
    generator = torch.Generator().manual_seed(seed)
    loader = torch.utils.data.DataLoader(
        range(len(data)),
        batch_size=pairs_per_step,
        shuffle=True,
        generator=generator,
        collate_fn=data.batch,
        drop_last=True,
    )
    while True:
        yield from loader
