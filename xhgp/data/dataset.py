"""Opening a nuScenes-format dataroot (real nuScenes or the town) with clear errors instead of tracebacks."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from xhgp.data.demo import DEMO_VERSION, demo_dataroot
from xhgp.data.project_towns import making_command
from xhgp.errors import UserError

if TYPE_CHECKING:
    from nuscenes import NuScenes


class MissingDataroot(UserError):
    """A dataroot that is not a directory; `command` makes it when it is one of the project's towns."""

    def __init__(self, root: Path, command: str | None) -> None:
        self.root, self.command = root, command
        made_by = f": make it with `{command}`" if command else ""
        super().__init__(f"dataroot {root} does not exist or is not a directory{made_by}")


def resolve_dataroot(dataroot: str | Path | None, version: str | None) -> tuple[Path, str]:
    """(dataroot, version): the shipped demo town when `dataroot` is None."""
    if dataroot is None:
        return demo_dataroot(), version or DEMO_VERSION
    try:
        root = Path(dataroot).expanduser()
        is_dir = root.is_dir()
        found = (
            sorted(p.name for p in root.iterdir() if p.is_dir() and (p / "sample.json").is_file())
            if is_dir
            else []
        )
    except (
        OSError,
        ValueError,
        RuntimeError,
    ) as exc:  # NUL byte, a name too long, a symlink loop, no permission
        raise UserError(f"dataroot {str(dataroot)[:200]!r} cannot be used ({exc})") from None
    if not is_dir:
        raise MissingDataroot(root, making_command(root) if not root.exists() else None)
    if version is None:
        if not found:
            raise UserError(
                f"dataroot {root} holds no nuScenes tables (no sub-directory with sample.json): "
                "is it a nuScenes-format dataroot?"
            )
        if len(found) != 1:
            raise UserError(f"dataroot {root} has several table directories {found}: give --version")
        version = found[0]
    return root, version


def _unreadable_table(tables: Path) -> str | None:
    """The first table file of a version directory that is not valid JSON of the expected shape (a list)."""
    for path in sorted(tables.glob("*.json")):
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            return f"{path.name} is not valid JSON ({exc})"
        if not isinstance(data, list):
            return f"{path.name} holds {type(data).__name__}, not a list of records"
    return None


def open_nuscenes(
    dataroot: str | Path | None = None, version: str | None = None, verbose: bool = False
) -> NuScenes:
    """Load the tables through the unmodified devkit; a broken dataroot gives one UserError naming the file."""
    from nuscenes import NuScenes

    root, version = resolve_dataroot(dataroot, version)
    try:
        tables = root / version
        is_dir = tables.is_dir()
    except (OSError, ValueError) as exc:
        raise UserError(f"--version {str(version)[:80]!r} cannot be used ({exc})") from None
    if not is_dir:
        candidates = sorted(p.name for p in root.iterdir() if p.is_dir() and p.name.startswith("v"))
        raise UserError(f"dataroot {root} has no version directory {version!r}; found {candidates}")
    try:
        return NuScenes(version=version, dataroot=str(root), verbose=verbose)
    except FileNotFoundError as exc:
        raise UserError(f"dataroot {root}, version {version}: missing file {exc.filename}") from None
    except (KeyError, IndexError, AssertionError, TypeError, ValueError, AttributeError) as exc:
        bad = _unreadable_table(tables)  # only now read each table again, to name the broken one
        what = bad or f"the tables are inconsistent ({type(exc).__name__}: {str(exc)[:200]})"
        raise UserError(
            f"dataroot {root}, version {version}: {what}; restore the file or rebuild the dataset"
        ) from None


def map_name_of_sample(nusc: NuScenes, sample_token: str) -> str:
    """The map (log location) a sample was recorded on."""
    scene = nusc.get("scene", nusc.get("sample", sample_token)["scene_token"])
    return nusc.get("log", scene["log_token"])["location"]
