"""The on-disk cache of extracted splits: `xhgp extract` writes it, evaluation and training read it.

Layout of one split (a directory named after its key):
    manifest.json            what the key was made of, and the split's tokens
    entries/<token>.json.gz  one Scene per prediction token (gzipped JSON), written atomically
    packed.pt                the split's graphs, written by the graph layer (`xhgp.packed_graphs`)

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
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nuscenes import NuScenes
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from tqdm import tqdm

from xhgp.atomic_files import temporary_path, write_atomic
from xhgp.constants import GZIP_LEVEL, PREDICTION_SPLITS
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
    # token -> what `extract_split`'s `derive` returned for each Scene this call extracted
    derived: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)


def split_directory(
    nusc: NuScenes, split: str, settings: ExtractionSettings, out: Path | None, limit: int | None = None
) -> tuple[Path, dict]:
    key, inputs = cache_key(nusc, split if limit is None else f"{split}[:{limit}]", settings)
    base = Path(out) if out is not None else cache_root() / "scenes"
    name = f"{nusc.version}-{split}-{key}" if limit is None else f"{nusc.version}-{split}-first{limit}-{key}"
    return base / name, inputs


# --- parallel extraction (fork: workers inherit the parent's loaded devkit and map index) ---------------
Derive = Callable[[Scene, SceneExtractor], Any]  # computed where a Scene is extracted (`extract_split`)
_WORKER: tuple[SceneExtractor, Derive | None] | None = None


def one_torch_thread() -> None:
    """A forked worker's torch runs one thread (when its parent loaded torch: extraction's `derive` and
    packing build tensors); the pools' initializer."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


def _extract_one(token: str) -> tuple[str, str | None, str | None, Any]:
    """(token, the Scene's JSON, None, derived) or (token, None, the error, None)."""
    extractor, derive = _WORKER
    try:
        scene = extractor.scene(token)
        return token, scene.to_json(), None, None if derive is None else derive(scene, extractor)
    except Exception as exc:  # reported per token; one bad sample must not stop a split
        return token, None, f"{type(exc).__name__}: {exc}", None


def entry_path(directory: Path, token: str) -> Path:
    return directory / "entries" / f"{token}{ENTRY_SUFFIX}"


def write_entry(path: Path, text: str) -> None:
    """Gzip-compressed Scene JSON (exact, about 5x smaller), written atomically; mtime 0 for stable bytes."""
    tmp = temporary_path(path)
    with (
        open(tmp, "wb") as raw,
        gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=GZIP_LEVEL, mtime=0) as f,
    ):
        f.write(text.encode())
    os.replace(tmp, path)


def read_entry(path: Path) -> Scene:
    with gzip.open(path, "rt") as f:
        return Scene.from_json(f.read())


@contextlib.contextmanager
def locked(directory: Path, name: str = ".lock") -> Iterator[None]:
    """One extraction of a split at a time: a second process waits here, then reuses what the first wrote
    (`name`: the lock file; the packer of the graph layer holds its own)."""
    with open(directory / name, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def split_tokens(nusc: NuScenes, split: str) -> list[str]:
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
    redo: Sequence[str] = (),
    derive: Derive | None = None,
) -> ExtractResult:
    """Extract (or resume) a split's Scene entries into the cache; returns what was done.

    `limit` keeps the split's first N tokens (a quick look at a big split); it is part of the cache key.
    `redo`: tokens whose entries were found damaged (by whoever read them): extracted again, counted corrupt.
    `derive(scene, extractor)`: run on each Scene extracted in this call, in the process that extracted it;
    its results come back in `ExtractResult.derived` (so a caller need not read those entries back).
    """
    start = time.perf_counter()
    tokens = split_tokens(nusc, split)
    if limit is not None:
        tokens = tokens[:limit]
    directory, inputs = split_directory(nusc, split, settings, out, limit)
    (directory / "entries").mkdir(parents=True, exist_ok=True)
    with locked(directory):
        write_atomic(
            directory / "manifest.json", json.dumps({**inputs, "tokens": tokens}, indent=1, sort_keys=True)
        )
        if limit is not None:
            _reuse_full_split_entries(directory, split_directory(nusc, split, settings, out)[0], tokens)
        for token in redo:
            entry_path(directory, token).unlink(missing_ok=True)
        todo = [t for t in tokens if not entry_path(directory, t).is_file()]
        failed, derived = (
            _extract_tokens(nusc, split, directory, todo, settings, workers, progress, derive)
            if todo
            else ({}, {})
        )
    reused = len(tokens) - len(todo)
    return ExtractResult(
        directory, len(tokens), len(todo), reused, len(redo), failed, time.perf_counter() - start, derived
    )


def _extract_tokens(
    nusc: NuScenes,
    split: str,
    directory: Path,
    todo: list[str],
    settings: ExtractionSettings,
    workers: int,
    progress: bool,
    derive: Derive | None = None,
) -> tuple[dict[str, str], dict[str, Any]]:
    """Extract `todo` into entries (forked workers share the parent's devkit); returns (token -> error,
    token -> derived)."""
    global _WORKER
    entries = directory / "entries"
    extractor = SceneExtractor(nusc, settings)
    extractor.map_index(extractor.helper.get_map_name_from_sample_token(todo[0].split("_")[1]))
    _WORKER = (extractor, derive)
    failed: dict[str, str] = {}
    derived: dict[str, Any] = {}
    bar = tqdm(total=len(todo), desc=f"extract {split}", unit="sample", disable=not progress)
    try:
        if workers > 1:
            with mp.get_context("fork").Pool(workers, initializer=one_torch_thread) as pool:
                for token, text, error, value in pool.imap_unordered(_extract_one, todo, chunksize=8):
                    _store(entries, token, text, error, value, failed, derived)
                    bar.update()
        else:
            for token in todo:
                _store(entries, *_extract_one(token), failed, derived)
                bar.update()
    finally:
        bar.close()
        _WORKER = None
    return failed, derived


def _reuse_full_split_entries(directory: Path, full: Path, tokens: list[str]) -> None:
    """A limited split copies what the whole split's cache already has (same settings and data) instead of
    extracting it again."""
    if not (full / "entries").is_dir():
        return
    for token in tokens:
        src, dst = entry_path(full, token), entry_path(directory, token)
        if src.is_file() and not dst.is_file():
            shutil.copyfile(src, dst)


def _store(
    entries: Path,
    token: str,
    text: str | None,
    error: str | None,
    value: Any,
    failed: dict[str, str],
    derived: dict[str, Any],
) -> None:
    if text is None:
        failed[token] = error or "unknown error"
    else:
        write_entry(entries / f"{token}{ENTRY_SUFFIX}", text)
        if value is not None:
            derived[token] = value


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
    tokens = split_tokens(nusc, split)[:limit] if limit is not None else split_tokens(nusc, split)
    scenes, extractor = [], None
    for t in tokens:
        path = entry_path(result.directory, t)
        try:
            scenes.append(read_entry(path))
        except (OSError, EOFError, ValueError, KeyError, TypeError):  # damaged after it was checked: redo it
            extractor = extractor or SceneExtractor(nusc, settings)
            scene = extractor.scene(t)
            write_entry(path, scene.to_json())
            scenes.append(scene)
    return scenes
