"""Files written all or nothing: into a temporary name of this process beside the target, then renamed over
it, so a reader (or a full disk) never meets half a file and a failed write leaves no temporary behind."""

from __future__ import annotations

import os
from pathlib import Path


def temporary_path(path: Path) -> Path:
    """A temporary name of this process next to `path` (two processes never write the same temporary)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_atomic(path: Path, data: bytes | str) -> Path:
    """Write `data` (str as UTF-8) to `path` whole or not at all; the OSError of a failed write is raised
    with the previous file, if any, untouched."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    try:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
