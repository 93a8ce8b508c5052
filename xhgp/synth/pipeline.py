"""`xhgp synth`: build the town, simulate it, cut scenes and write a nuScenes-format dataroot.

The dataroot is assembled in a temporary directory beside the output and moved into place at the end, so an
interrupted or failed run leaves nothing half-written.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import tempfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from xhgp.errors import UserError
from xhgp.synth import town
from xhgp.synth.agent_types import vtypes_xml
from xhgp.synth.defaults import DEFAULT_SCENES
from xhgp.synth.demand import DemandSettings, write_demand
from xhgp.synth.layout import TOWN_OPTIONS, LayoutOptions, TownLayout, grid_layout
from xhgp.synth.map_export import export_map
from xhgp.synth.map_records import empty_map
from xhgp.synth.resim_bundle import write_bundle
from xhgp.synth.scenes import SAMPLES_PER_SCENE, SceneWindow, agents_by_step, annotate, candidate_windows
from xhgp.synth.simulate import STEP_S, Track, read_tracks, run_simulation
from xhgp.synth.splits import SPLITS, assign_scene_names
from xhgp.synth.tables import MAP_PNG, Tables, build_tables

OTHER_MAPS = {  # the devkit loads all four locations; the town lives in onenorth, the rest are empty
    "singapore-hollandvillage": (2808.3, 2922.9),
    "singapore-queenstown": (3228.6, 3687.1),
    "boston-seaport": (2979.5, 2118.1),
}
WARMUP_S = 120.0


def _black_png(size: int = 64) -> bytes:
    """A small black greyscale PNG: the devkit only checks that map.json's file exists."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    header = struct.pack(">IIBBBBB", size, size, 8, 0, 0, 0, 0)
    pixels = zlib.compress(b"".join(b"\x00" + b"\x00" * size for _ in range(size)), 9)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", pixels) + chunk(b"IEND", b"")


@dataclass(frozen=True)
class SynthSettings:
    """What to generate: the seed, scenes per split, the version directory's name and the street layout."""

    seed: int = 0
    scenes: dict[str, int] = field(default_factory=lambda: dict(DEFAULT_SCENES))
    version: str = "v1.0-trainval"
    demand: DemandSettings | None = None
    layout: LayoutOptions = TOWN_OPTIONS


@dataclass(frozen=True)
class TownRun:
    """A simulated town: its layout, the SUMO network, every agent's track and the seeded candidate ego
    windows."""

    layout: TownLayout
    net: Path
    tracks: dict[str, Track]
    candidates: list[tuple[str, int]]  # (ego id, first step), seeded order


def check_output_dir(out: Path) -> None:
    """Refuse an output folder that exists and is not empty (nothing is overwritten)."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UserError(f"output directory {out} exists and is not empty: choose a new path or remove it")


def simulate_town(
    work: Path,
    seed: int,
    demand: DemandSettings,
    progress: bool = True,
    layout: TownLayout = town.TOWN_LAYOUT,
) -> TownRun:
    """Build `layout`'s network, write the demand, run SUMO and read the tracks, all under `work`."""
    steps = tqdm(total=3, desc="simulate", unit="stage", disable=not progress)
    net = town.build_network(work, seed, layout)
    steps.update()
    write_demand(net, work / "demand.rou.xml", seed, demand)
    (work / "vtypes.add.xml").write_text(vtypes_xml())
    steps.update()
    run_simulation(
        net, work / "demand.rou.xml", work / "vtypes.add.xml", work / "fcd.xml", demand.end_s, seed
    )
    tracks = read_tracks(work / "fcd.xml")
    steps.update()
    steps.close()
    candidates = candidate_windows(tracks, int(WARMUP_S / STEP_S), np.random.default_rng(seed))
    return TownRun(layout, net, tracks, candidates)


def export_dataroot(
    root: Path,
    version: str,
    windows: list[SceneWindow],
    run: TownRun,
    seed: int,
    descriptions: dict[str, str] | None = None,
    progress: bool = True,
) -> Tables:
    """Annotate `windows` and write the dataroot under `root` (which must not exist yet)."""
    by_step = agents_by_step(run.tracks)
    boxes = [annotate(w, run.tracks, by_step) for w in tqdm(windows, desc="annotate", disable=not progress)]
    tables = build_tables(windows, boxes, run.tracks, seed)
    for scene in tables.records["scene"]:
        if descriptions and scene["name"] in descriptions:
            scene["description"] += f"; {descriptions[scene['name']]}"
    write_dataroot(root, version, tables, export_map(run.net, run.layout))
    write_bundle(root, run.net.parent, seed, tables.instance_agents, run.layout.describe())
    return tables


def default_demand(n_scenes: int) -> DemandSettings:
    """Traffic demand long enough for `n_scenes` scene windows after the warm-up."""
    return DemandSettings(end_s=WARMUP_S + max(300.0, 6.0 * n_scenes))


def synthesize(out: Path, settings: SynthSettings, progress: bool = True) -> dict:
    """Write a nuScenes-format dataroot to `out`; returns a summary (scene and token counts per split)."""
    check_output_dir(out)
    named = assign_scene_names(settings.scenes)
    if not named:
        raise UserError("no scenes requested: give at least one split a positive number of scenes")
    demand = settings.demand or default_demand(len(named))
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".xhgp-synth-", dir=out.parent) as tmp:
        layout = grid_layout(settings.layout)
        run = simulate_town(Path(tmp) / "sumo", settings.seed, demand, progress, layout)
        if len(run.candidates) < len(named):
            raise UserError(
                f"the simulation yielded {len(run.candidates)} usable ego windows, fewer than the {len(named)} "
                "scenes asked for: ask for fewer scenes"
            )
        windows = [
            SceneWindow(split, name, ego, start)
            for (split, name), (ego, start) in zip(named, run.candidates, strict=False)
        ]
        root = Path(tmp) / "dataroot"
        tables = export_dataroot(root, settings.version, windows, run, settings.seed, progress=progress)
        move_into_place(root, out)
    return {"layout": layout.name} | summarize(tables, windows)


def move_into_place(root: Path, out: Path) -> None:
    """Move the finished dataroot `root` to `out` (replacing its empty folder)."""
    if out.exists():
        out.rmdir()
    shutil.move(str(root), str(out))


def _dump(path: Path, obj: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f, indent=None, separators=(",", ":"))
        f.write("\n")


def write_dataroot(root: Path, version: str, tables: Tables, town_map: dict) -> None:
    """Lay out the tables, the four expansion maps, the prediction split and the map PNG under `root`."""
    for name, records in tables.records.items():
        _dump(root / version / f"{name}.json", records)
    _dump(root / "maps" / "expansion" / f"{town.MAP_NAME}.json", town_map)
    for name, canvas in OTHER_MAPS.items():
        _dump(root / "maps" / "expansion" / f"{name}.json", empty_map(canvas))
    _dump(root / "maps" / "prediction" / "prediction_scenes.json", tables.prediction_scenes)
    (root / MAP_PNG).write_bytes(_black_png())
    os.chmod(root, 0o755)


def summarize(tables: Tables, windows: list[SceneWindow]) -> dict:
    """Scene and prediction token counts per split."""
    per_split: dict[str, dict[str, int]] = {s: {"scenes": 0, "prediction_tokens": 0} for s in SPLITS}
    for w in windows:
        per_split[w.split]["scenes"] += 1
        per_split[w.split]["prediction_tokens"] += len(tables.prediction_scenes[w.name])
    return {
        "scenes": len(windows),
        "samples": len(windows) * SAMPLES_PER_SCENE,
        "annotations": len(tables.records["sample_annotation"]),
        "instances": len(tables.records["instance"]),
        "splits": {k: v for k, v in per_split.items() if v["scenes"]},
    }
