"""Opening a nuScenes-format dataroot (real nuScenes or the town) with clear errors instead of tracebacks."""

from __future__ import annotations

import json
from pathlib import Path

from nuscenes import NuScenes

from xhgp.data.demo import DEMO_VERSION, demo_dataroot
from xhgp.errors import UserError


def resolve_dataroot(dataroot: str | Path | None, version: str | None) -> tuple[Path, str]:
    """(dataroot, version): the shipped demo town when `dataroot` is None."""
    if dataroot is None:
        return demo_dataroot(), version or DEMO_VERSION
    root = Path(dataroot).expanduser()
    if not root.is_dir():
        raise UserError(f"dataroot {root} does not exist or is not a directory")
    if version is None:
        found = sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "sample.json").is_file())
        if len(found) != 1:
            raise UserError(f"dataroot {root}: give --version (found table directories: {found or 'none'})")
        version = found[0]
    return root, version


def open_nuscenes(
    dataroot: str | Path | None = None, version: str | None = None, verbose: bool = False
) -> NuScenes:
    """Load the tables through the unmodified devkit; a broken dataroot gives one UserError."""
    root, version = resolve_dataroot(dataroot, version)
    tables = root / version
    if not tables.is_dir():
        candidates = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name.startswith("v"))
        raise UserError(f"dataroot {root} has no version directory {version!r}; found {candidates}")
    try:
        return NuScenes(version=version, dataroot=str(root), verbose=verbose)
    except FileNotFoundError as exc:
        raise UserError(f"dataroot {root}, version {version}: missing file {exc.filename}") from exc
    except json.JSONDecodeError as exc:
        raise UserError(f"dataroot {root}, version {version}: a table is not valid JSON ({exc})") from exc
    except (KeyError, IndexError, AssertionError) as exc:
        raise UserError(f"dataroot {root}, version {version}: tables are inconsistent ({exc!r})") from exc


def map_name_of_sample(nusc: NuScenes, sample_token: str) -> str:
    """The map (log location) a sample was recorded on."""
    scene = nusc.get("scene", nusc.get("sample", sample_token)["scene_token"])
    return nusc.get("log", scene["log_token"])["location"]
