"""`SceneProvider`: factual Scenes by token, maps by name and tokens by split, with each dataset loaded once.

The data layer's one door for everything above it (the DSL binds scenario files through it, the runner and
studies fetch samples through it): a dataset is opened once per (dataroot, version), a Scene is extracted
once per token, and a map is loaded once per map name - each scene's own map, so on real nuScenes (four
maps) every sample is checked against the map it was recorded on.

The devkit loads only when something needs it: the splits, the Scenes and the map areas already in the
dataset's start-up index (`scene_index.py`) come from disk, so `cf check` on a file seen before neither
imports nor loads the devkit. What the devkit makes is stored in the index for the next start.
"""

from __future__ import annotations

import difflib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from xhgp.constants import PREDICTION_SPLITS
from xhgp.data.dataset import resolve_dataroot
from xhgp.data.map_areas import MapAreas
from xhgp.data.scene import Scene
from xhgp.data.scene_index import SceneIndex
from xhgp.errors import UserError

if TYPE_CHECKING:
    from nuscenes import NuScenes
    from nuscenes.map_expansion.map_api import NuScenesMap

    from xhgp.data.nuscenes import SceneExtractor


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
    """One dataset: the prediction tokens of every split, factual Scenes by token, maps and their areas.

    `nusc` (the devkit's tables) and `extractor` load on first use; `splits`, `scene` and `areas` serve
    what the start-up index holds without them (`index` None: no index, always the devkit)."""

    dataroot: str
    version: str
    index: SceneIndex | None = None
    _nusc: NuScenes | None = field(default=None, repr=False)
    _extractor: SceneExtractor | None = field(default=None, repr=False)
    _splits: dict[str, list[str]] | None = field(default=None, repr=False)
    _maps: dict[str, NuScenesMap] = field(default_factory=dict, repr=False)
    _areas: dict[str, MapAreas] = field(default_factory=dict, repr=False)
    _scenes: dict[str, Scene] = field(default_factory=dict, repr=False)
    _timestamps: dict[str, int] | None = field(default=None, repr=False)

    @property
    def nusc(self) -> NuScenes:
        """The devkit's tables (`load_tables`)."""
        return self.load_tables()

    def load_tables(self) -> NuScenes:
        """The devkit's tables, loaded on the first call (a broken dataroot is a UserError naming the file)."""
        if self._nusc is None:
            from xhgp.data.dataset import open_nuscenes

            self._nusc = open_nuscenes(self.dataroot, self.version)
        return self._nusc

    @property
    def extractor(self) -> SceneExtractor:
        """The Scene extractor over the devkit's tables, made on first use."""
        if self._extractor is None:
            from xhgp.data.nuscenes import SceneExtractor

            self._extractor = SceneExtractor(self.nusc)
        return self._extractor

    @property
    def splits(self) -> dict[str, list[str]]:
        """{split: prediction tokens} of every prediction split ([] for a split the dataset lacks)."""
        if self._splits is None:
            self._splits = self.index.splits() if self.index is not None else None
        if self._splits is None:
            from nuscenes.eval.prediction.splits import get_prediction_challenge_split

            self.load_tables()  # a broken dataroot fails here, with the devkit's checks
            self._splits = {}
            for split in PREDICTION_SPLITS:
                try:
                    self._splits[split] = get_prediction_challenge_split(split, dataroot=self.dataroot)
                except FileNotFoundError:
                    self._splits[split] = []
            if self.index is not None:
                self.index.store_splits(self._splits)
        return self._splits

    def open(self) -> Dataset:
        """Read the splits now (from the index, else through the devkit), so that a broken dataroot fails
        here rather than at its first Scene; returns self."""
        _ = self.splits
        return self

    @property
    def tokens(self) -> set[str]:
        """Every prediction token of the dataset's splits."""
        return {t for tokens in self.splits.values() for t in tokens}

    def scene(self, token: str) -> Scene:
        """The factual Scene of a prediction token (extracted once, then kept in the index)."""
        if token not in self._scenes:
            if token not in self.tokens:
                raise UnknownToken(token, self.dataroot, len(self.tokens), self.similar(token))
            scene = self.index.scene(token) if self.index is not None else None
            if scene is None:
                scene = self.extractor.scene(token)
                if self.index is not None:
                    self.index.store_scene(scene)
            self._scenes[token] = scene
        return self._scenes[token]

    def sample_timestamp(self, sample_token: str) -> int:
        """A sample's timestamp (microseconds), from the devkit's tables when they are loaded, else from the
        sample table's file alone (re-simulation needs no more of the devkit)."""
        if self._nusc is not None:
            return int(self._nusc.get("sample", sample_token)["timestamp"])
        if self._timestamps is None:
            path = Path(self.dataroot) / self.version / "sample.json"
            try:
                rows = json.loads(path.read_text())
                self._timestamps = {r["token"]: int(r["timestamp"]) for r in rows}
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise UserError(f"{path} cannot be read as the nuScenes sample table ({exc})") from None
        if sample_token not in self._timestamps:
            raise UserError(f"no sample {sample_token!r} in {Path(self.dataroot) / self.version}/sample.json")
        return self._timestamps[sample_token]

    def map(self, map_name: str) -> NuScenesMap:
        """The map expansion of `map_name` (e.g. a Scene's `map_name`), loaded once."""
        if map_name not in self._maps:
            from xhgp.data.nuscenes import load_map

            self._maps[map_name] = load_map(self.dataroot, map_name)
        return self._maps[map_name]

    def areas(self, map_name: str) -> MapAreas:
        """Where agents can be on `map_name` (drivable area, walkways, crossings), built once."""
        if map_name not in self._areas:
            areas = self.index.areas(map_name) if self.index is not None else None
            if areas is None:
                areas = MapAreas.of_map(self.map(map_name))
                if self.index is not None:
                    self.index.store_areas(areas)
            self._areas[map_name] = areas
        return self._areas[map_name]

    def similar(self, token: str, n: int = 3) -> list[str]:
        """The closest tokens by spelling (a mistyped character), then other samples of the same instance."""
        close = difflib.get_close_matches(token, sorted(self.tokens), n=1, cutoff=0.9)
        instance = token.split("_")[0]
        same = sorted(t for t in self.tokens if t.split("_")[0] == instance and t not in close)
        return (close + same)[:n]


@dataclass
class SceneProvider:
    """Datasets by (dataroot, version), the shipped demo town when both are None. `use_index`: serve what
    the start-up index holds (False: always the devkit, and nothing written to the index)."""

    default_dataroot: str | None = None
    default_version: str | None = None
    use_index: bool = True
    _datasets: dict = field(default_factory=dict, repr=False)

    def dataset(self, dataroot: str | Path | None = None, version: str | None = None) -> Dataset:
        """The Dataset of (dataroot, version) (None: the provider's defaults), opened once and kept."""
        dataroot = self.default_dataroot if dataroot is None else str(dataroot)
        version = self.default_version if version is None else version
        key = (dataroot, version)
        if key not in self._datasets:
            root, version = resolve_dataroot(dataroot, version)
            if not (root / version).is_dir():  # the devkit's loader names what is missing
                from xhgp.data.dataset import open_nuscenes

                open_nuscenes(root, version)
            index = SceneIndex(root, version) if self.use_index else None
            self._datasets[key] = Dataset(str(root), version, index)
        return self._datasets[key]

    def scene(self, token: str, dataroot: str | Path | None = None, version: str | None = None) -> Scene:
        """The factual Scene of prediction token `token` in (dataroot, version)."""
        return self.dataset(dataroot, version).scene(token)
