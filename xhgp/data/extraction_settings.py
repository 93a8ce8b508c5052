"""What decides the Scenes extracted from a dataset, without the devkit: the extraction settings, the code
version and a fingerprint of the dataset's files. Both on-disk caches (cache.py's splits, scene_index.py's
start-up index) key on them, so a changed setting, dataset or extraction never reuses a stale Scene."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from xhgp.constants import SCENE_EXTENT
from xhgp.data.traversal import TraversalSettings

EXTRACTION_CODE_VERSION = 4  # bump when extraction or graph code changes what it produces
FINGERPRINT_TABLES = ("sample", "sample_annotation", "instance", "scene", "log")


@dataclass(frozen=True)
class ExtractionSettings:
    """Everything that changes what is extracted; part of the cache key."""

    extent: tuple[float, float, float, float] = SCENE_EXTENT  # x_min, x_max, y_min, y_max (agent frame)
    proximal_distance_m: float = 4.0
    proximal_yaw_rad: float = math.pi / 4
    categories: tuple[str, ...] = ("vehicle.", "human.")  # prefixes of the agent categories kept
    traversal: TraversalSettings = field(default_factory=TraversalSettings)

    def key(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)


DEFAULT_SETTINGS = ExtractionSettings()


def table_fingerprint(dataroot: str | Path, version: str) -> dict:
    """{file: [size, mtime_ns] or None} of the tables, the prediction split file and the map expansions
    that extraction reads (`os.stat` only: cheap enough for every start-up)."""
    root = Path(dataroot)
    files = [Path(version) / f"{t}.json" for t in FINGERPRINT_TABLES]
    files += [Path("maps/prediction/prediction_scenes.json")]
    files += sorted(p.relative_to(root) for p in (root / "maps" / "expansion").glob("*.json"))
    out = {}
    for rel in files:
        st = (root / rel).stat() if (root / rel).exists() else None
        out[str(rel)] = [st.st_size, st.st_mtime_ns] if st else None
    return out
