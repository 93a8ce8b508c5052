"""Training batches sliced straight out of packed splits: what `Batch.from_data_list` makes of the graphs
the splits' `__getitem__` returns, without building a HeteroData per graph.

PyG's way (a HeteroData per graph, then its generic collation) is a large share of a training step
(benchmarks/train_profile.py); here every column of the batch is one concatenation of the graphs'
slices, with the node counts and increments kept as Python integers.
tests/training/test_packed_batches.py compares every attribute, slice and increment with PyG's collation.

A `PackedSource` is one packed split as training reads it: optionally given unknown agent futures (NaN)
where it has none (`ensure_agent_futures`) and a graph-level `counterfactual` flag, so factual and
counterfactual samples batch together.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import accumulate

import torch
from torch_geometric.data import Batch, HeteroData

from xhgp.graph import UNKNOWN_FUTURES, ensure_agent_futures
from xhgp.graph_schema import PEDESTRIAN, VEHICLE
from xhgp.packed_graphs import PackedField, PackedSplit


@dataclass(frozen=True)
class PackedSource:
    """One packed split as training reads it. with_futures: agent stores without futures get unknown ones;
    counterfactual: the graph-level flag every graph carries (None: no flag)."""

    split: PackedSplit
    with_futures: bool = False
    counterfactual: bool | None = None

    def graph(self, i: int) -> HeteroData:
        """Graph i as the batches hold it."""
        graph = self.split[i]
        if self.with_futures:
            graph = ensure_agent_futures(graph)
        if self.counterfactual is not None:
            graph.counterfactual = torch.tensor([self.counterfactual])
        return graph


class _Column:
    """One attribute of one source: a packed field, or unknown futures made up per graph (`rows`: the field
    whose sizes give the graph's rows, `fill`: (shape after the rows, value))."""

    def __init__(self, field: PackedField | None, rows: PackedField | None = None, fill: tuple = ()) -> None:
        self.field, self.rows, self.fill = field, rows, fill
        self.dim = field.dim if field is not None else 0

    def size(self, i: int) -> int:
        return (self.field or self.rows).size(i)

    def slice(self, i: int) -> torch.Tensor:
        if self.field is not None:
            return self.field.slice(i)
        shape, value = self.fill
        return torch.full((self.size(i), *shape), value)


def _columns(source: PackedSource) -> dict[tuple, _Column]:
    """(store key or None, attribute) -> column, the made-up futures and flag included."""
    columns = {(f.key, f.attr): _Column(f) for f in source.split.fields}
    if source.with_futures:
        for node_type in (VEHICLE, PEDESTRIAN):
            if (node_type, "future") not in columns:
                rows = columns[(node_type, "x")].field
                for attr, shape, value in UNKNOWN_FUTURES:
                    columns[(node_type, attr)] = _Column(None, rows, (shape, value))
    return columns


class PackedBatcher:
    """Batches of graphs of several packed sources, each graph named by (source, index in it)."""

    def __init__(self, sources: Sequence[PackedSource]) -> None:
        self.sources = list(sources)
        self._columns = [_columns(s) for s in self.sources]
        self._layouts = [s.graph(0) if len(s.split) else None for s in self.sources]  # stores, in order

    def batch(self, graphs: Sequence[tuple[int, int]]) -> Batch:
        """`Batch.from_data_list([sources[s].graph(i) for s, i in graphs])`, built from the packed tensors."""
        if not graphs:
            raise ValueError("a batch needs at least one graph")
        template = self._layouts[graphs[0][0]]
        count = len(graphs)
        out = Batch(_base_cls=HeteroData)
        out.stores_as(template)
        nodes = {
            key: [self._columns[s][(key, "x")].size(i) for s, i in graphs] for key in template.node_types
        }
        slice_dict: dict = {}
        inc_dict: dict = {}
        keyed = {store._key: store for store in out.stores}
        for key, attr in self._columns[graphs[0][0]]:
            columns = [self._columns[s][(key, attr)] for s, _ in graphs]
            values = [c.slice(i) for c, (_, i) in zip(columns, graphs, strict=True)]
            dim = columns[0].dim
            sizes = [c.size(i) for c, (_, i) in zip(columns, graphs, strict=True)]
            incs = torch.zeros(count, dtype=torch.long)
            if attr == "edge_index":
                src, _, dst = key
                starts = [list(accumulate(nodes[nt][:-1], initial=0)) for nt in (src, dst)]
                incs = torch.tensor([[[a], [b]] for a, b in zip(*starts, strict=True)])
                values = values[:1] + [v + inc for v, inc in zip(values[1:], incs[1:], strict=True)]
            store = keyed[key] if key is not None else out
            store[attr] = torch.cat(values, dim=dim)
            self._record(slice_dict, inc_dict, key, attr, torch.tensor([0, *accumulate(sizes)]), incs)
        flags = [self.sources[s].counterfactual for s, _ in graphs]
        if flags[0] is not None:
            out.counterfactual = torch.tensor(flags)
            self._record(
                slice_dict,
                inc_dict,
                None,
                "counterfactual",
                torch.arange(count + 1),
                torch.zeros(count, dtype=torch.long),
            )
        out.token = [self.sources[s].split.tokens[i] for s, i in graphs]
        self._record(slice_dict, inc_dict, None, "token", torch.arange(count + 1), None)
        for key, counts in nodes.items():
            keyed[key].batch = (
                torch.zeros(counts[0], dtype=torch.long)
                if count == 1
                else torch.repeat_interleave(torch.arange(count), torch.tensor(counts))
            )
            keyed[key].ptr = torch.tensor([0, *accumulate(counts)])
        out._num_graphs = count
        out._slice_dict = slice_dict
        out._inc_dict = inc_dict
        return out

    @staticmethod
    def _record(
        slice_dict: dict,
        inc_dict: dict,
        key: object,
        attr: str,
        slices: torch.Tensor,
        incs: torch.Tensor | None,
    ) -> None:
        if key is None:  # graph-level attributes sit at the top, as PyG keeps them
            slice_dict[attr], inc_dict[attr] = slices, incs
        else:
            slice_dict.setdefault(key, {})[attr] = slices
            inc_dict.setdefault(key, {})[attr] = incs


class PackedTrainingSet(torch.utils.data.Dataset):
    """The samples of several packed sources, one after the other (as a ConcatDataset of their graphs);
    `loader` batches them with `PackedBatcher`."""

    def __init__(self, sources: Sequence[PackedSource]) -> None:
        self.batcher = PackedBatcher(sources)
        self.sources = self.batcher.sources
        self._starts = list(accumulate((len(s.split) for s in self.sources), initial=0))

    def __len__(self) -> int:
        return self._starts[-1]

    def locate(self, i: int) -> tuple[int, int]:
        """(source, index in it) of sample i."""
        if not 0 <= i < len(self):
            raise IndexError(f"sample {i} of {len(self)}")
        s = next(k for k in range(len(self.sources)) if i < self._starts[k + 1])
        return s, i - self._starts[s]

    def __getitem__(self, i: int) -> HeteroData:
        s, j = self.locate(i)
        return self.sources[s].graph(j)

    def batch(self, indices: Sequence[int]) -> Batch:
        """The samples `indices` as one batch (what PyG's DataLoader makes of them)."""
        return self.batcher.batch([self.locate(int(i)) for i in indices])

    def loader(
        self,
        batch_size: int,
        shuffle: bool = False,
        generator: torch.Generator | None = None,
        sampler: torch.utils.data.Sampler | None = None,
    ) -> torch.utils.data.DataLoader:
        """A DataLoader over the sample indices whose collation builds the batch (the order a DataLoader of
        this dataset draws with the same generator or sampler)."""
        return torch.utils.data.DataLoader(
            SampleIndices(self),
            batch_size=batch_size,
            shuffle=shuffle if sampler is None else None,
            generator=generator,
            sampler=sampler,
            collate_fn=self.batch,
        )


class SampleIndices(torch.utils.data.Dataset):
    """The indices 0..n-1 of `samples` (what a `PackedTrainingSet.loader` draws; its collation builds the
    batch)."""

    def __init__(self, samples: PackedTrainingSet) -> None:
        self.samples = samples

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> int:
        return i
