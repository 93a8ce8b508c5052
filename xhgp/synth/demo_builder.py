"""Building the shipped demo dataset: 10 scenes (mini_train 8, mini_val 2) that hold the paper's situations.

The town is simulated once; a pool of candidate scenes is exported to a scratch dataroot and searched with the
devkit-based detectors of `situations.py`; a greedy cover picks scenes so that mini_train holds every
situation (and mini_val as many as two scenes can); the chosen scenes are exported under the mini names.
"""

from __future__ import annotations

import tarfile
import tempfile
from pathlib import Path

from nuscenes import NuScenes
from tqdm import tqdm

from xhgp.errors import UserError
from xhgp.synth.pipeline import (
    check_output_dir,
    default_demand,
    export_dataroot,
    move_into_place,
    simulate_town,
)
from xhgp.synth.scenes import SceneWindow
from xhgp.synth.situations import SITUATIONS, DatasetView, find_situations
from xhgp.synth.splits import assign_scene_names

DEMO_VERSION = "v1.0-mini"
POOL_SIZE = 40


def _greedy_cover(found: dict[str, set[str]], n: int, exclude: set[str]) -> list[str]:
    """Pick `n` scenes: first to cover the most uncovered situations, then the richest."""
    chosen: list[str] = []
    uncovered = set(SITUATIONS)
    for _ in range(n):
        pool = [s for s in found if s not in exclude and s not in chosen]
        if not pool:
            break
        best = max(pool, key=lambda s: (len(found[s] & uncovered), len(found[s]), s))
        chosen.append(best)
        uncovered -= found[best]
    return chosen


def build_demo(out: Path, seed: int = 7, progress: bool = True) -> dict[str, list[str]]:
    """Write the demo dataroot to `out`; returns {scene name: situations found in it}."""
    check_output_dir(out)
    named = assign_scene_names({"mini_train": 8, "mini_val": 2})
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".xhgp-demo-", dir=out.parent) as tmp:
        run = simulate_town(Path(tmp) / "sumo", seed, default_demand(POOL_SIZE), progress)
        pool_names = assign_scene_names({"train": POOL_SIZE})
        pool = [
            SceneWindow(split, name, ego, start)
            for (split, name), (ego, start) in zip(pool_names, run.candidates, strict=False)
        ]
        scratch = Path(tmp) / "pool"
        tables = export_dataroot(scratch, DEMO_VERSION, pool, run, seed, progress=progress)
        view = DatasetView.open(NuScenes(DEMO_VERSION, str(scratch), verbose=False))
        found: dict[str, set[str]] = {}
        for w in tqdm(pool, desc="situations", disable=not progress):
            hits = find_situations(view, tables.prediction_scenes[w.name][::2])
            found[w.name] = {k for k, v in hits.items() if v}
        train = _greedy_cover(found, 8, set())
        val = _greedy_cover(found, 2, set(train))
        missing = set(SITUATIONS) - set().union(*(found[s] for s in train))
        if missing:
            raise UserError(f"seed {seed}: no demo scenes with {sorted(missing)}; try another --seed")
        by_name = {w.name: w for w in pool}
        windows = [
            SceneWindow(split, name, by_name[src].ego_id, by_name[src].start_step)
            for (split, name), src in zip(named, train + val, strict=True)
        ]
        situations = {w.name: sorted(found[src]) for w, src in zip(windows, train + val, strict=True)}
        root = Path(tmp) / "dataroot"
        descriptions = {name: "situations: " + (", ".join(s) or "none") for name, s in situations.items()}
        export_dataroot(root, DEMO_VERSION, windows, run, seed, descriptions, progress=progress)
        move_into_place(root, out)
    return situations


def pack(dataroot: Path, archive: Path) -> None:
    """Compress a dataroot into a reproducible .tar.xz (sorted names, zeroed owners and times)."""

    def clean(info: tarfile.TarInfo) -> tarfile.TarInfo:
        info.uid = info.gid = 0
        info.uname = info.gname = ""
        info.mtime = 0
        info.mode = 0o755 if info.isdir() else 0o644
        return info

    files = sorted(p for p in dataroot.rglob("*"))
    with tarfile.open(archive, "w:xz", preset=9) as tar:
        for path in files:
            tar.add(path, arcname=str(path.relative_to(dataroot)), recursive=False, filter=clean)
