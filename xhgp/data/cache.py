"""The on-disk cache of extracted splits: `xhgp extract` writes it, training reads it.

Layout of one split (a directory named after its key):
    manifest.json            what the key was made of, and the split's tokens
    entries/<token>.json.gz  one Scene per prediction token (gzipped JSON), written atomically
    packed.pt                all graphs of the split as concatenated tensors + counts (loaded with
                             `torch.load(weights_only=True)`; no per-sample JSON parsing when training)

The key hashes the dataset (dataroot, version and a fingerprint of its tables and maps), the split, the
extraction settings and `EXTRACTION_CODE_VERSION`, so a changed setting or dataset never reuses a stale
cache. A corrupt entry is reported and extracted again; a corrupt packed file is rebuilt from the entries.
"""

from __future__ import annotations

import contextlib
import fcntl
import gzip
import hashlib
import json
import multiprocessing as mp
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from nuscenes import NuScenes
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from torch_geometric.data import HeteroData
from tqdm import tqdm

from xhgp.constants import PREDICTION_SPLITS
from xhgp.data.demo import cache_root
from xhgp.data.extraction_settings import (
    DEFAULT_SETTINGS,
    EXTRACTION_CODE_VERSION,
    ExtractionSettings,
    table_fingerprint,
)
from xhgp.data.nuscenes import SceneExtractor
from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.graph import build_heterograph, with_agent_futures
from xhgp.graph_schema import EDGE_TYPES, NODE_TYPES, edge_key

PACKED_FORMAT = 1
ENTRY_SUFFIX = ".json.gz"
SPLITS = PREDICTION_SPLITS


def dataset_fingerprint(nusc: NuScenes) -> dict:
    return table_fingerprint(nusc.dataroot, nusc.version)


def cache_key(nusc: NuScenes, split: str, settings: ExtractionSettings) -> tuple[str, dict]:
    """(short hash, the inputs it hashes)."""
    inputs = {
        "dataroot": str(Path(nusc.dataroot).resolve()),
        "version": nusc.version,
        "tables": dataset_fingerprint(nusc),
        "split": split,
        "settings": json.loads(settings.key()),
        "code_version": EXTRACTION_CODE_VERSION,
    }
    digest = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]
    return digest, inputs


@dataclass(frozen=True)
class ExtractResult:
    directory: Path
    tokens: int
    extracted: int
    reused: int
    corrupt: int
    failed: dict[str, str]
    seconds: float


def split_directory(
    nusc: NuScenes, split: str, settings: ExtractionSettings, out: Path | None, limit: int | None = None
) -> tuple[Path, dict]:
    key, inputs = cache_key(nusc, split if limit is None else f"{split}[:{limit}]", settings)
    base = Path(out) if out is not None else cache_root() / "scenes"
    name = f"{nusc.version}-{split}-{key}" if limit is None else f"{nusc.version}-{split}-first{limit}-{key}"
    return base / name, inputs


# --- parallel extraction (fork: workers inherit the parent's loaded devkit and map index) ---------------
_WORKER: SceneExtractor | None = None


def _extract_one(token: str) -> tuple[str, str | None, str | None]:
    try:
        return token, _WORKER.scene(token).to_json(), None
    except Exception as exc:  # reported per token; one bad sample must not stop a split
        return token, None, f"{type(exc).__name__}: {exc}"


def _entry(directory: Path, token: str) -> Path:
    return directory / "entries" / f"{token}{ENTRY_SUFFIX}"


def _write_entry(path: Path, text: str) -> None:
    """Gzip-compressed Scene JSON (exact, about 5x smaller), written atomically; mtime 0 for stable bytes."""
    tmp = _tmp(path)
    with open(tmp, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", mtime=0) as f:
        f.write(text.encode())
    os.replace(tmp, path)


def _read_entry(path: Path) -> Scene:
    with gzip.open(path, "rt") as f:
        return Scene.from_json(f.read())


def _write_atomic(path: Path, text: str) -> None:
    tmp = _tmp(path)
    tmp.write_text(text)
    os.replace(tmp, path)


def _tmp(path: Path) -> Path:
    """A temporary name of this process next to `path` (two processes never write the same temporary)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def _locked(directory: Path):
    """One extraction of a split at a time: a second process waits here, then reuses what the first wrote."""
    with open(directory / ".lock", "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _tokens(nusc: NuScenes, split: str) -> list[str]:
    if split not in SPLITS:
        raise UserError(f"unknown split {split!r}: choose one of {', '.join(SPLITS)}")
    try:
        tokens = get_prediction_challenge_split(split, dataroot=nusc.dataroot)
    except FileNotFoundError:
        raise UserError(
            f"{nusc.dataroot} has no maps/prediction/prediction_scenes.json: it is not a prediction "
            "dataset (the devkit's prediction challenge split file lists the tokens of each split)"
        ) from None
    except (ValueError, KeyError, TypeError) as exc:
        raise UserError(
            f"{nusc.dataroot}/maps/prediction/prediction_scenes.json is unreadable ({exc})"
        ) from None
    if not tokens:
        raise UserError(f"split {split} of {nusc.dataroot} has no prediction tokens")
    return tokens


def extract_split(
    nusc: NuScenes,
    split: str,
    out: Path | None = None,
    settings: ExtractionSettings = DEFAULT_SETTINGS,
    workers: int = 1,
    progress: bool = True,
    limit: int | None = None,
) -> ExtractResult:
    """Extract (or resume) a split into the cache and pack it; returns what was done.

    `limit` keeps the split's first N tokens (a quick look at a big split); it is part of the cache key.
    """
    start = time.perf_counter()
    tokens = _tokens(nusc, split)
    if limit is not None:
        tokens = tokens[:limit]
    directory, inputs = split_directory(nusc, split, settings, out, limit)
    entries = directory / "entries"
    entries.mkdir(parents=True, exist_ok=True)
    with _locked(directory):
        return _extract_locked(
            nusc, split, directory, inputs, tokens, settings, workers, progress, limit, out, start
        )


def _extract_locked(nusc, split, directory, inputs, tokens, settings, workers, progress, limit, out, start):
    global _WORKER
    entries = directory / "entries"
    _write_atomic(
        directory / "manifest.json", json.dumps({**inputs, "tokens": tokens}, indent=1, sort_keys=True)
    )

    if limit is not None:
        _reuse_full_split_entries(directory, split_directory(nusc, split, settings, out)[0], tokens)
    todo = [t for t in tokens if not _entry(directory, t).is_file()]
    corrupt = 0
    packed = _packed_index(directory)
    if not todo and packed is not None and packed[0] == tokens:
        # reuse only entries of the size they had when packed: a truncated or overwritten entry is re-extracted
        changed = [t for t, size in zip(*packed, strict=True) if _entry(directory, t).stat().st_size != size]
        if not changed:
            return ExtractResult(directory, len(tokens), 0, len(tokens), 0, {}, time.perf_counter() - start)
        corrupt = len(changed)
        if progress:
            print(
                f"{len(changed)} cache entries in {entries} changed since they were packed: extracting them again"
            )
        for token in changed:
            _entry(directory, token).unlink(missing_ok=True)
        todo = changed
    reused = len(tokens) - len(todo)
    _WORKER = SceneExtractor(nusc, settings)
    failed: dict[str, str] = {}
    for attempt in range(2):  # the second pass re-extracts entries found corrupt while packing
        if todo:
            _WORKER.map_index(_WORKER.helper.get_map_name_from_sample_token(todo[0].split("_")[1]))
            bar = tqdm(total=len(todo), desc=f"extract {split}", unit="sample", disable=not progress)
            if workers > 1:
                with mp.get_context("fork").Pool(workers) as pool:
                    for token, text, error in pool.imap_unordered(_extract_one, todo, chunksize=8):
                        _store(entries, token, text, error, failed)
                        bar.update()
            else:
                for token in todo:
                    _store(entries, *_extract_one(token), failed)
                    bar.update()
            bar.close()
        bad = _pack(directory, [t for t in tokens if t not in failed], progress, _WORKER)
        if not bad or attempt == 1:
            for token in bad:
                failed[token] = "entry unreadable after re-extraction"
            break
        corrupt += len(bad)
        if progress:
            print(f"{len(bad)} corrupt cache entries in {entries}: extracting them again")
        for token in bad:
            _entry(directory, token).unlink(missing_ok=True)
        todo = bad
    _WORKER = None
    return ExtractResult(
        directory, len(tokens), len(tokens) - reused, reused, corrupt, failed, time.perf_counter() - start
    )


def _reuse_full_split_entries(directory: Path, full: Path, tokens: list[str]) -> None:
    """A limited split copies what the whole split's cache already has (same settings and data) instead of
    extracting it again."""
    if not (full / "entries").is_dir():
        return
    for token in tokens:
        src, dst = _entry(full, token), _entry(directory, token)
        if src.is_file() and not dst.is_file():
            shutil.copyfile(src, dst)


def _packed_index(directory: Path) -> tuple[list[str], list[int]] | None:
    """(tokens, entry sizes in bytes) of the packed file, or None when it is absent, unreadable or old."""
    try:
        packed = torch.load(directory / "packed.pt", weights_only=True)
        if not packed.get("agent_futures"):
            return None  # packed before graphs carried the agents' recorded futures: pack again
        return list(packed["tokens"]), [int(b) for b in packed["entry_bytes"]]
    except Exception:  # absent, unreadable or written before entry sizes were kept: pack again
        return None


def _store(entries: Path, token: str, text: str | None, error: str | None, failed: dict[str, str]) -> None:
    if text is None:
        failed[token] = error or "unknown error"
    else:
        _write_entry(entries / f"{token}{ENTRY_SUFFIX}", text)


# --- packing: many small graphs as a few concatenated tensors ------------------------------------------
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


def _pack(directory: Path, tokens: list[str], progress: bool, extractor: SceneExtractor) -> list[str]:
    """Write packed.pt from the entries, each graph with the other agents' recorded futures (the training
    loss's interaction term reads them); returns the tokens whose entry could not be read."""
    graphs, good, bad = [], [], []
    for token in tqdm(tokens, desc="pack", unit="sample", disable=not progress, leave=False):
        try:
            scene = _read_entry(_entry(directory, token))
        except (OSError, EOFError, ValueError, KeyError, TypeError):
            bad.append(token)
            continue
        graphs.append(
            with_agent_futures(build_heterograph(scene), scene, extractor.recorded_agent_futures(scene))
        )
        good.append(token)
    if bad:
        return bad
    pack_graphs(
        directory / "packed.pt",
        good,
        graphs,
        agent_futures=True,
        entry_bytes=[_entry(directory, t).stat().st_size for t in good],
    )
    return []


def pack_graphs(path: Path, tokens: list[str], graphs: list[HeteroData], **extra) -> None:
    """Write graphs as one packed file (concatenated tensors + counts) that `PackedSplit` reads; `extra`
    entries (lists, numbers, strings) are stored beside them. Written atomically."""
    columns: dict[str, list[torch.Tensor]] = {}
    dims: dict[str, int] = {}
    for graph in graphs:
        for name, (tensor, dim) in _fields(graph).items():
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
    tmp = _tmp(path)
    torch.save(packed, tmp)
    os.replace(tmp, path)


class PackedSplit(torch.utils.data.Dataset):
    """A cached split as a Dataset of HeteroData, sliced out of the packed tensors (no JSON parsing)."""

    def __init__(self, directory: Path) -> None:
        path = Path(directory) / "packed.pt"
        try:
            packed = torch.load(path, weights_only=True)
            if packed.get("format") != PACKED_FORMAT:
                raise ValueError(f"format {packed.get('format')!r}")
        except FileNotFoundError:
            raise UserError(f"no packed split in {directory}: run `xhgp extract` for it") from None
        except Exception as exc:
            raise UserError(
                f"the packed split {path} is unreadable ({exc}): run `xhgp extract` again to rebuild it"
            ) from None
        self.directory = Path(directory)
        self.tokens: list[str] = packed["tokens"]
        self.meta = {
            k: v for k, v in packed.items() if isinstance(v, str)
        }  # what made it (pack_graphs extras)
        self._dims = packed["dims"]
        self._data = packed["data"]
        self._offsets = {
            k: torch.cat([torch.zeros(1, dtype=torch.long), c.cumsum(0)]) for k, c in packed["counts"].items()
        }

    def __len__(self) -> int:
        return len(self.tokens)

    def __getitem__(self, i: int) -> HeteroData:
        graph = HeteroData()
        for name, data in self._data.items():
            lo, hi = int(self._offsets[name][i]), int(self._offsets[name][i + 1])
            value = data.narrow(self._dims[name], lo, hi - lo)
            if name == "y":
                graph.y = value
                continue
            owner, attr = name.split("/")
            key = tuple(owner.split("__")) if "__" in owner else owner
            graph[key][attr] = value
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


def load_scenes(
    nusc: NuScenes,
    split: str,
    out: Path | None = None,
    settings: ExtractionSettings = DEFAULT_SETTINGS,
    limit: int | None = None,
    progress: bool = True,
) -> list[Scene]:
    """The Scenes of a split from the cache (extracted first if needed), in split order."""
    result = extract_split(nusc, split, out, settings, progress=progress, limit=limit)
    if result.failed:
        raise UserError(
            f"{len(result.failed)} samples of {split} could not be extracted; run `xhgp extract` to see them"
        )
    tokens = _tokens(nusc, split)[:limit] if limit is not None else _tokens(nusc, split)
    scenes, extractor = [], None
    for t in tokens:
        path = _entry(result.directory, t)
        try:
            scenes.append(_read_entry(path))
        except (OSError, EOFError, ValueError, KeyError, TypeError):  # damaged after it was checked: redo it
            extractor = extractor or SceneExtractor(nusc, settings)
            scene = extractor.scene(t)
            _write_entry(path, scene.to_json())
            scenes.append(scene)
    return scenes
