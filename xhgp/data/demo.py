"""The shipped demo dataset: a compressed nuScenes-format dataroot of the synthetic town (v1.0-mini).

It is unpacked on first use into the user cache (`$XHGP_CACHE` or `~/.cache/xhgp`), in a directory named
after the archive's hash, so a new archive never reuses an old unpacking. Unpacking goes to a temporary
directory that is renamed when complete: an interrupted unpack is redone, never half-used.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tarfile
import tempfile
from pathlib import Path

from xhgp.errors import UserError

DEMO_ARCHIVE = Path(__file__).resolve().parent.parent / "demo" / "town-mini.tar.xz"
DEMO_VERSION = "v1.0-mini"
_COMPLETE = ".unpacked"


def cache_root() -> Path:
    """The user cache directory for the project's data (`$XHGP_CACHE`, else `~/.cache/xhgp`)."""
    env = os.environ.get("XHGP_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "xhgp"


def file_digest(path: Path) -> str:
    """The first 16 hex digits of the file's SHA-256."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def is_demo_dataroot(root: str | Path) -> bool:
    """Whether `root` is an unpacking of the demo archive (wherever it lies: the marker travels with it)."""
    return (Path(root) / _COMPLETE).is_file()


def demo_dataroot(archive: Path = DEMO_ARCHIVE) -> Path:
    """Path of the unpacked demo dataroot, unpacking it first if needed."""
    if not archive.is_file():
        raise UserError(f"the demo archive {archive} is missing: reinstall the package (pip install -e .)")
    target = cache_root() / "demo" / f"town-mini-{file_digest(archive)}"
    if (target / _COMPLETE).is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".unpack-", dir=target.parent) as tmp:
        try:
            with tarfile.open(archive, "r:xz") as tar:
                tar.extractall(tmp, filter="data")
        except (tarfile.TarError, EOFError, OSError) as exc:
            raise UserError(f"the demo archive {archive} is corrupt ({exc}): reinstall the package") from exc
        (Path(tmp) / _COMPLETE).write_text("ok\n")
        if target.exists():  # a stale, incomplete unpacking
            shutil.rmtree(target)
        os.replace(tmp, target)
        Path(tmp).mkdir()  # TemporaryDirectory wants something to clean up
    return target
