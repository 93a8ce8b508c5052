"""Packed graphs: a split's heterographs as a few concatenated tensors (`packed.pt` in the split's cache
directory), so training slices graphs out of tensors instead of parsing JSON and building graphs.

`extract_and_pack` is what `xhgp extract` and training call: the Scene entries of the data layer's cache
(`xhgp.data.cache`), then the graphs built from them, each with the other agents' recorded futures (the
interaction term of the training loss reads them). The packed file keeps each entry's size in bytes; an
entry of another size (truncated, overwritten) is extracted again, and so is one that cannot be read while
packing. Loaded with `torch.load(weights_only=True)`.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from nuscenes import NuScenes
from torch_geometric.data import HeteroData
from tqdm import tqdm

from xhgp.data.cache import (
    ExtractResult,
    entry_path,
    extract_split,
    locked,
    one_torch_thread,
    read_entry,
    split_directory,
    split_tokens,
    temporary_path,
)
from xhgp.data.extraction_settings import DEFAULT_SETTINGS, ExtractionSettings
from xhgp.data.nuscenes import SceneExtractor
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.graph import build_heterograph, with_agent_futures
from xhgp.graph_schema import EDGE_TYPES, NODE_TYPES, edge_key

PACKED_FORMAT = 2  # 2: agent nodes carry their nuScenes attribute (`attribute`)
PACKED_FILE = "packed.pt"


def extract_and_pack(
    nusc: NuScenes,
    split: str,
    out: Path | None = None,
    settings: ExtractionSettings = DEFAULT_SETTINGS,
    workers: int = 1,
    progress: bool = True,
    limit: int | None = None,
) -> ExtractResult:
    """Extract (or resume) a split into the cache and pack its graphs; returns what was done (the entries
    packed again because they changed or could not be read count as corrupt)."""
    start = time.perf_counter()
    directory, _ = split_directory(nusc, split, settings, out, limit)
    directory.mkdir(parents=True, exist_ok=True)
    with locked(directory, name=".pack-lock"):  # one packer; the entries' own lock is the extractor's
        # each extracted Scene's graph is built where it was extracted: packing reads back only the entries
        # an earlier run wrote
        result = extract_split(nusc, split, out, settings, workers, progress, limit, derive=graph_fields)
        every = split_tokens(nusc, split)
        tokens = [t for t in every[:limit] if t not in result.failed]
        changed = _changed_since_packed(directory, tokens)
        if changed == []:
            return replace(result, seconds=time.perf_counter() - start, derived={})
        if changed:
            if progress:
                print(f"{len(changed)} cache entries changed since they were packed: extracting them again")
            again = extract_split(nusc, split, out, settings, 1, progress, limit, changed, graph_fields)
            result = _merged(result, again)
        extractor = SceneExtractor(nusc, settings)  # the agents' recorded futures of each graph
        for attempt in range(2):  # the second pass re-extracts entries found unreadable while packing
            bad = _pack(directory, tokens, progress, extractor, workers, result.derived)
            if not bad:
                break
            if attempt == 1:
                failed = {**result.failed, **dict.fromkeys(bad, "entry unreadable after re-extraction")}
                result = replace(result, failed=failed)
                break
            if progress:
                print(f"{len(bad)} corrupt cache entries in {directory / 'entries'}: extracting them again")
            again = extract_split(nusc, split, out, settings, 1, progress, limit, bad, graph_fields)
            result = _merged(result, again)
    return replace(result, seconds=time.perf_counter() - start, derived={})


def _merged(first: ExtractResult, again: ExtractResult) -> ExtractResult:
    """Counts of an extraction and the re-extraction of some of its entries."""
    return replace(
        first,
        extracted=first.extracted + again.extracted,
        reused=first.reused - again.extracted,
        corrupt=first.corrupt + again.corrupt,
        failed={**first.failed, **again.failed},
        derived={**first.derived, **again.derived},
    )


def _changed_since_packed(directory: Path, tokens: list[str]) -> list[str] | None:
    """The tokens whose entry changed size since the packed file was written ([]: it is current), or None
    when it must be packed again (absent, unreadable, of other tokens, or written before graphs carried
    the agents' recorded futures)."""
    try:
        packed = torch.load(directory / PACKED_FILE, weights_only=True)
        current = packed.get("format") == PACKED_FORMAT and packed.get("agent_futures")
        if not current or list(packed["tokens"]) != tokens:
            return None
        sizes = [int(b) for b in packed["entry_bytes"]]
    except Exception:  # absent, unreadable or written before entry sizes were kept: pack again
        return None
    return [
        t for t, size in zip(tokens, sizes, strict=True) if entry_path(directory, t).stat().st_size != size
    ]


def _pack(
    directory: Path,
    tokens: list[str],
    progress: bool,
    extractor: SceneExtractor,
    workers: int = 1,
    known: dict[str, dict[str, tuple[np.ndarray, int]]] | None = None,
) -> list[str]:
    """Write packed.pt from the entries, their graphs built by `workers` forked processes (in split order
    whatever the number), except the tokens whose graph fields are `known` (built from the Scene just
    extracted, the same numbers); returns the tokens whose entry could not be read (then nothing is
    written)."""
    global _PACKER
    _PACKER = (directory, extractor)
    known = known or {}
    fields_of: dict[str, dict[str, tuple[np.ndarray, int]] | None] = dict(known)
    unread = [t for t in tokens if t not in known]
    bar = tqdm(total=len(tokens), desc="pack", unit="sample", disable=not progress, leave=False)
    bar.update(len(tokens) - len(unread))
    try:
        if workers > 1 and len(unread) > 1:
            with mp.get_context("fork").Pool(workers, initializer=one_torch_thread) as pool:
                for token, fields in pool.imap(_entry_graph_fields, unread, chunksize=16):
                    fields_of[token] = fields
                    bar.update()
        else:
            for token in unread:
                fields_of[token] = _entry_graph_fields(token)[1]
                bar.update()
    finally:
        bar.close()
        _PACKER = None
    graphs, bad = [], []
    for token in tokens:
        _collect(token, fields_of[token], graphs, bad)
    if bad:
        return bad
    pack_fields(
        directory / PACKED_FILE,
        tokens,
        graphs,
        agent_futures=True,
        entry_bytes=[entry_path(directory, t).stat().st_size for t in tokens],
    )
    return []


# --- parallel packing (fork: workers inherit the parent's devkit; one torch thread each) ----------------
_PACKER: tuple[Path, SceneExtractor] | None = None


def _entry_graph_fields(token: str) -> tuple[str, dict[str, tuple[np.ndarray, int]] | None]:
    """`graph_fields` of a token's cache entry (None: the entry is unreadable)."""
    directory, extractor = _PACKER
    try:
        scene = read_entry(entry_path(directory, token))
    except (OSError, EOFError, ValueError, KeyError, TypeError):
        return token, None
    return token, graph_fields(scene, extractor)


def graph_fields(scene: Scene, extractor: SceneExtractor) -> dict[str, tuple[np.ndarray, int]]:
    """A Scene's graph with its agents' recorded futures, as numpy fields (name -> (array, dim))."""
    return graph_fields_with(scene, extractor.recorded_agent_futures(scene))


def graph_fields_with(scene: Scene, futures: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, int]]:
    """A Scene's graph with these agent futures ({instance token: [12, 2] metres, agent frame}), as numpy
    fields (name -> (array, dim)), which `pack_fields` writes once made tensors again (`field_tensors`)."""
    graph = with_agent_futures(build_heterograph(scene), scene, futures)
    return {name: (t.numpy(), dim) for name, (t, dim) in _fields(graph).items()}


def field_tensors(fields: dict[str, tuple[np.ndarray, int]]) -> dict[str, tuple[torch.Tensor, int]]:
    """`graph_fields` as the tensors `pack_fields` takes (the same memory)."""
    return {name: (torch.from_numpy(a), dim) for name, (a, dim) in fields.items()}


def _collect(
    token: str, fields: dict[str, tuple[np.ndarray, int]] | None, graphs: list, bad: list[str]
) -> None:
    if fields is None:
        bad.append(token)
    else:
        graphs.append(field_tensors(fields))


def _fields(graph: HeteroData) -> dict[str, tuple[torch.Tensor, int]]:
    """name -> (tensor, concatenation dim) for every tensor of a graph."""
    out = {"y": (graph.y, 0)}
    for nt in NODE_TYPES:
        for attr, value in graph[nt].items():
            out[f"{nt}/{attr}"] = (value, 0)
    for et in EDGE_TYPES:
        for attr, value in graph[et].items():
            out[f"{edge_key(et)}/{attr}"] = (value, 1 if attr == "edge_index" else 0)
    return out


def pack_graphs(path: Path, tokens: list[str], graphs: list[HeteroData], **extra) -> None:
    """Write graphs as one packed file (concatenated tensors + counts) that `PackedSplit` reads; `extra`
    entries (lists, numbers, strings) are stored beside them. Written atomically."""
    pack_fields(path, tokens, [_fields(graph) for graph in graphs], **extra)


def pack_fields(
    path: Path, tokens: list[str], graphs: list[dict[str, tuple[torch.Tensor, int]]], **extra
) -> None:
    """`pack_graphs` of graphs given as their fields (`_fields`: name -> (tensor, concatenation dim))."""
    columns: dict[str, list[torch.Tensor]] = {}
    dims: dict[str, int] = {}
    for fields in graphs:
        for name, (tensor, dim) in fields.items():
            columns.setdefault(name, []).append(tensor)
            dims[name] = dim
    packed = {
        "format": PACKED_FORMAT,
        "tokens": list(tokens),
        **extra,
        "dims": dims,
        "counts": {
            k: torch.tensor([t.shape[dims[k]] for t in v], dtype=torch.long) for k, v in columns.items()
        },
        "data": {k: torch.cat(v, dim=dims[k]) for k, v in columns.items()},
    }
    tmp = temporary_path(path)
    torch.save(packed, tmp)
    os.replace(tmp, path)


@dataclass(frozen=True)
class PackedField:
    """One attribute of a packed split: every graph's tensor concatenated along `dim`; graph i's part is
    `offsets[i]:offsets[i + 1]`; key: its store (a node type, an edge type, None for graph-level)."""

    data: torch.Tensor
    dim: int
    offsets: list[int]
    key: str | tuple[str, str, str] | None
    attr: str

    def size(self, i: int) -> int:
        return self.offsets[i + 1] - self.offsets[i]

    def slice(self, i: int) -> torch.Tensor:
        """Graph i's tensor (a view of the packed one)."""
        return self.data.narrow(self.dim, self.offsets[i], self.size(i))


class PackedSplit(torch.utils.data.Dataset):
    """A cached split as a Dataset of HeteroData, sliced out of the packed tensors (no JSON parsing)."""

    def __init__(self, directory: Path) -> None:
        path = Path(directory) / "packed.pt"
        try:
            packed = torch.load(path, weights_only=True)
        except FileNotFoundError:
            raise UserError(f"no packed split in {directory}: run `xhgp extract` for it") from None
        except Exception as exc:
            raise UserError(
                f"the packed split {path} is unreadable ({exc}): run `xhgp extract` again to rebuild it"
            ) from None
        if not isinstance(packed, dict) or packed.get("format") != PACKED_FORMAT:
            found = packed.get("format") if isinstance(packed, dict) else None
            raise UserError(
                f"the packed graphs in {path} are of format {found!r}, this xhgp reads {PACKED_FORMAT} "
                "(its graphs carry each agent's nuScenes attribute): make them again - `xhgp extract` for "
                "a split's cache, `xhgp cf training-data` for counterfactual samples"
            )
        self.directory = Path(directory)
        self.tokens: list[str] = packed["tokens"]
        self.meta = {
            k: v for k, v in packed.items() if isinstance(v, str)
        }  # what made it (pack_graphs extras)
        self.fields: list[PackedField] = []
        for name, data in packed["data"].items():
            owner, _, attr = name.rpartition("/")
            key = (tuple(owner.split("__")) if "__" in owner else owner) if owner else None
            offsets = [0, *packed["counts"][name].cumsum(0).tolist()]
            self.fields.append(PackedField(data, packed["dims"][name], offsets, key, attr))

    def __len__(self) -> int:
        return len(self.tokens)

    def __getitem__(self, i: int) -> HeteroData:
        graph = HeteroData()
        for field in self.fields:
            value = field.slice(i)
            if field.key is None:
                graph[field.attr] = value
            else:
                graph[field.key][field.attr] = value
        graph.token = self.tokens[i]
        return graph


def load_split(
    nusc: NuScenes,
    split: str,
    out: Path | None = None,
    settings: ExtractionSettings = DEFAULT_SETTINGS,
    limit: int | None = None,
) -> PackedSplit:
    """The packed graphs of a split extracted before with the same dataset, settings and code."""
    directory, _ = split_directory(nusc, split, settings, out, limit)
    return PackedSplit(directory)
