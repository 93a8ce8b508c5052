"""Output folders: `check_writable`, asked before any work is done, and one job per folder at a time.

`FolderLock` is an advisory lock (`fcntl.flock`) on `OUT/.xhgp-lock`, held while a study
computes and writes there. A second `xhgp cf study` on the same folder says who holds it and waits; then it
finds the first one's rows in the store and reuses them instead of computing them again.

The lock is released by the kernel when its holder exits, however it exits (kill -9 included), so a crashed
study never leaves a stale lock behind. Taking it again in the same process (the CLI around `run_study` and
`write_study`, `run_study` itself) nests.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import tempfile
from pathlib import Path
from typing import TextIO

from xhgp.errors import UserError

LOCK_NAME = ".xhgp-lock"
_held: dict[Path, tuple[TextIO, int]] = {}  # folder -> (lock file, nesting depth) in this process


def check_writable(directory: Path, what: str = "outputs") -> None:
    """One clear UserError, before any work, when `directory` cannot take files (a path through a file, a
    read-only or immutable folder, a pseudo file system such as /proc). Folders it creates to find out are
    removed again, so a failed check - or a run that stops later on a bad file - leaves nothing behind."""
    directory = Path(directory)
    created: list[Path] = []
    try:
        existing = directory
        while not existing.exists() and existing != existing.parent:
            created.append(existing)
            existing = existing.parent
        if not existing.is_dir():
            raise UserError(
                f"cannot write {what} to {directory}: {existing} is a file, not a folder; pass another --out"
            )
        for folder in reversed(created):
            folder.mkdir()
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".xhgp-write-check-"):
            pass
    except OSError as exc:
        raise UserError(
            f"cannot write {what} to {directory}: {exc.strerror or exc}; pass another --out"
        ) from None
    finally:
        for folder in created:
            with contextlib.suppress(OSError):
                folder.rmdir()


class FolderLock:
    """`with FolderLock(out, "study"):` - wait until no other process works in `out`, then hold it."""

    def __init__(self, folder: Path, what: str = "job", announce: TextIO | None = None) -> None:
        self.folder = Path(folder).resolve()
        self.what = what
        self.announce = announce if announce is not None else sys.stderr

    def __enter__(self) -> FolderLock:
        if self.folder in _held:
            handle, depth = _held[self.folder]
            _held[self.folder] = (handle, depth + 1)
            return self
        check_writable(self.folder, f"the {self.what}")
        self.folder.mkdir(parents=True, exist_ok=True)
        handle = open(self.folder / LOCK_NAME, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            print(
                f"{self.folder}: {holder} is working here; waiting for it to finish (what it stored is "
                "reused, not computed again)",
                file=self.announce,
                flush=True,
            )
            fcntl.flock(handle, fcntl.LOCK_EX)
        handle.seek(0)
        handle.truncate()
        handle.write(f"xhgp {self.what} (pid {os.getpid()})\n")
        handle.flush()
        _held[self.folder] = (handle, 1)
        return self

    def __exit__(self, *exc) -> None:
        handle, depth = _held[self.folder]
        if depth > 1:
            _held[self.folder] = (handle, depth - 1)
            return
        del _held[self.folder]
        handle.seek(0)
        handle.truncate()
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
