"""The start-up index of a dataset: what `cf check` (and every command that binds a scenario) needs from a
dataroot, kept on disk so that a second start pays neither the devkit's table loading nor its imports.

Layout, under `$XHGP_CACHE/index/<version>-<key>/` (`~/.cache/xhgp` without the variable):
    splits.json               the prediction tokens of every split
    scenes/<token>.json.gz    each factual Scene extracted so far (gzipped JSON, exact)
    areas/<map>.json          a map's drivable and walkable areas (WKB, hex) and its canvas

The key hashes the resolved dataroot, the version, the dataset's file fingerprint (size and mtime of the
tables, the prediction split file and the maps: `extraction_settings.table_fingerprint`), the extraction
settings and `EXTRACTION_CODE_VERSION`. A changed dataset or extraction gives a new key, so an entry is never
stale; files are written atomically; an unreadable entry is dropped and made again from the devkit.
`rm -r ~/.cache/xhgp/index` clears it.
"""

from __future__ import annotations

import gzip
import hashlib
import json
from pathlib import Path

from xhgp.atomic_files import write_atomic
from xhgp.constants import GZIP_LEVEL
from xhgp.data.demo import cache_root
from xhgp.data.extraction_settings import (
    DEFAULT_SETTINGS,
    EXTRACTION_CODE_VERSION,
    ExtractionSettings,
    table_fingerprint,
)
from xhgp.data.map_areas import MapAreas
from xhgp.data.scene import Scene

INDEX_FORMAT = 1


def index_key(dataroot: Path, version: str, settings: ExtractionSettings = DEFAULT_SETTINGS) -> str:
    inputs = {
        "format": INDEX_FORMAT,
        "dataroot": str(Path(dataroot).resolve()),
        "version": version,
        "tables": table_fingerprint(dataroot, version),
        "settings": json.loads(settings.key()),
        "code_version": EXTRACTION_CODE_VERSION,
    }
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:16]


class SceneIndex:
    """One dataset's index directory. Reads return None for what is not there (or unreadable)."""

    def __init__(self, dataroot: Path, version: str, settings: ExtractionSettings = DEFAULT_SETTINGS) -> None:
        self.directory = cache_root() / "index" / f"{version}-{index_key(dataroot, version, settings)}"

    def _read(self, path: Path, unzip: bool = False):
        try:
            raw = path.read_bytes()
            return json.loads(gzip.decompress(raw) if unzip else raw)
        except FileNotFoundError:
            return None
        except (OSError, EOFError, ValueError):  # damaged: drop it, the caller makes it again
            path.unlink(missing_ok=True)
            return None

    def splits(self) -> dict[str, list[str]] | None:
        data = self._read(self.directory / "splits.json")
        if not isinstance(data, dict) or not all(isinstance(v, list) for v in data.values()):
            return None
        return data

    def store_splits(self, splits: dict[str, list[str]]) -> None:
        write_atomic(self.directory / "splits.json", json.dumps(splits).encode())

    def _scene_path(self, token: str) -> Path:
        return self.directory / "scenes" / f"{token}.json.gz"

    def scene(self, token: str) -> Scene | None:
        data = self._read(self._scene_path(token), unzip=True)
        if data is None:
            return None
        try:
            return Scene.from_dict(data)
        except (KeyError, TypeError, ValueError):
            self._scene_path(token).unlink(missing_ok=True)
            return None

    def store_scene(self, scene: Scene) -> None:
        write_atomic(
            self._scene_path(scene.token),
            gzip.compress(scene.to_json().encode(), compresslevel=GZIP_LEVEL, mtime=0),
        )

    def _areas_path(self, map_name: str) -> Path:
        return self.directory / "areas" / f"{map_name}.json"

    def areas(self, map_name: str) -> MapAreas | None:
        data = self._read(self._areas_path(map_name))
        if data is None:
            return None
        try:
            return MapAreas.from_dict(data)
        except (KeyError, TypeError, ValueError):
            self._areas_path(map_name).unlink(missing_ok=True)
            return None

    def store_areas(self, areas: MapAreas) -> None:
        write_atomic(self._areas_path(areas.map_name), json.dumps(areas.to_dict()).encode())
