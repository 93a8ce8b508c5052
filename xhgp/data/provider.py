"""`SceneProvider`: factual Scenes by token, maps by name and tokens by split, with each dataset loaded once.

The data layer's one door for everything above it (the DSL binds scenario files through it, the runner and
studies fetch samples through it): a dataset is opened once per (dataroot, version), a Scene is extracted
once per token, and a map is loaded once per map name - each scene's own map, so on real nuScenes (four
maps) every sample is checked against the map it was recorded on.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

from nuscenes import NuScenes
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.map_expansion.map_api import NuScenesMap

from xhgp.constants import PREDICTION_SPLITS
from xhgp.data.dataset import open_nuscenes
from xhgp.data.map_areas import MapAreas
from xhgp.data.nuscenes import SceneExtractor, load_map
from xhgp.data.scene import Scene
from xhgp.errors import UserError


class UnknownToken(UserError):
    """A prediction token that is not in the dataset; `suggestions` holds close tokens."""

    def __init__(self, token: str, dataroot: str, known: int, suggestions: list[str]) -> None:
        hint = f" (did you mean {suggestions[0]}?)" if suggestions else ""
        super().__init__(f"no prediction token {token!r} in {dataroot} ({known} tokens in its splits){hint}")
        self.token = token
        self.known = known
        self.suggestions = suggestions


@dataclass
class Dataset:
    """One opened dataset: the devkit tables, the extractor and the prediction tokens of every split."""

    nusc: NuScenes
    extractor: SceneExtractor
    splits: dict[str, list[str]]
    _maps: dict[str, NuScenesMap] = field(default_factory=dict, repr=False)
    _areas: dict[str, MapAreas] = field(default_factory=dict, repr=False)
    _scenes: dict[str, Scene] = field(default_factory=dict, repr=False)

    @property
    def tokens(self) -> set[str]:
        return {t for tokens in self.splits.values() for t in tokens}

    def scene(self, token: str) -> Scene:
        """The factual Scene of a prediction token (extracted once)."""
        if token not in self._scenes:
            if token not in self.tokens:
                raise UnknownToken(token, self.nusc.dataroot, len(self.tokens), self.similar(token))
            self._scenes[token] = self.extractor.scene(token)
        return self._scenes[token]

    def map(self, map_name: str) -> NuScenesMap:
        """The map expansion of `map_name` (e.g. a Scene's `map_name`), loaded once."""
        if map_name not in self._maps:
            self._maps[map_name] = load_map(self.nusc.dataroot, map_name)
        return self._maps[map_name]

    def areas(self, map_name: str) -> MapAreas:
        """Where agents can be on `map_name` (drivable area, walkways, crossings), built once."""
        if map_name not in self._areas:
            self._areas[map_name] = MapAreas(self.map(map_name))
        return self._areas[map_name]

    def similar(self, token: str, n: int = 3) -> list[str]:
        """The closest tokens by spelling (a mistyped character), then other samples of the same instance."""
        close = difflib.get_close_matches(token, sorted(self.tokens), n=1, cutoff=0.9)
        instance = token.split("_")[0]
        same = sorted(t for t in self.tokens if t.split("_")[0] == instance and t not in close)
        return (close + same)[:n]


def _split_or_empty(split: str, dataroot: str) -> list[str]:
    try:
        return get_prediction_challenge_split(split, dataroot=dataroot)
    except FileNotFoundError:
        return []


@dataclass
class SceneProvider:
    """Datasets by (dataroot, version), the shipped demo town when both are None."""

    default_dataroot: str | None = None
    default_version: str | None = None
    _datasets: dict = field(default_factory=dict, repr=False)

    def dataset(self, dataroot: str | Path | None = None, version: str | None = None) -> Dataset:
        dataroot = self.default_dataroot if dataroot is None else str(dataroot)
        version = self.default_version if version is None else version
        key = (dataroot, version)
        if key not in self._datasets:
            nusc = open_nuscenes(dataroot, version)
            splits = {s: _split_or_empty(s, nusc.dataroot) for s in PREDICTION_SPLITS}
            self._datasets[key] = Dataset(nusc, SceneExtractor(nusc), splits)
        return self._datasets[key]

    def scene(self, token: str, dataroot: str | Path | None = None, version: str | None = None) -> Scene:
        return self.dataset(dataroot, version).scene(token)
