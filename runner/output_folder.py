"""Output folders: `check_writable`, asked before any work is done, and one job per folder at a time.

`FolderLock` is an advisory lock (`fcntl.flock`) on `OUT/.xhgp-lock`, held while a study
computes and writes there. A second `xhgp cf study` on the same folder says who holds it and waits; then it
finds the first one's rows in the store and reuses them instead of computing them again.

The lock is released by the kernel when its holder exits, however it exits (kill -9 included), so a crashed
study never leaves a stale lock behind; a clean exit (a refusal included) also removes the lock file. Taking it again in the same process (the CLI around `run_study` and
`write_study`, `run_study` itself) nests.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import sys
import tempfile
from pathlib import Path
from typing import TextIO

from xhgp.errors import UserError

LOCK_NAME = ".xhgp-lock"
_held: dict[Path, tuple[TextIO, int, bool]] = {}  # folder -> (lock file, nesting depth, made it) here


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


_WHY = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is used up",
    errno.ENAMETOOLONG: "a name is longer than the file system allows (255 bytes a name)",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied",
    errno.EIO: "an input/output error (a failing disk or a lost network mount)",
}


def write_failure(exc: OSError, what: str, where: Path) -> UserError:
    """One clear UserError for an OSError met while writing `what` to `where`: what happened in words
    (ENOSPC: "the disk is full") and that nothing half-written was kept."""
    why = _WHY.get(exc.errno, exc.strerror or str(exc))
    return UserError(
        f"could not write {what} to {where}: {why}; nothing half-written was kept - free space or pass "
        "another --out, then run again"
    )


class FolderLock:
    """`with FolderLock(out, "study"):` - wait until no other process works in `out`, then hold it."""

    def __init__(self, folder: Path, what: str = "job", announce: TextIO | None = None) -> None:
        self.folder = Path(folder).resolve()
        self.what = what
        self.announce = announce if announce is not None else sys.stderr

    def __enter__(self) -> FolderLock:
        if self.folder in _held:
            handle, depth, created = _held[self.folder]
            _held[self.folder] = (handle, depth + 1, created)
            return self
        check_writable(self.folder, f"the {self.what}")
        created = not self.folder.exists()
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / LOCK_NAME
        while True:  # the holder removes the file as it leaves: lock again if what we hold was removed
            handle = open(path, "a+")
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
            try:
                if os.fstat(handle.fileno()).st_ino == os.stat(path).st_ino:
                    break
            except FileNotFoundError:
                pass
            handle.close()
        handle.seek(0)
        handle.truncate()
        handle.write(f"xhgp {self.what} (pid {os.getpid()})\n")
        handle.flush()
        _held[self.folder] = (handle, 1, created)
        return self

    def __exit__(self, *exc) -> None:
        """Release the lock, removing its file - and the folder when the lock made it and nothing else was
        written there (a refused run leaves no trace)."""
        handle, depth, created = _held[self.folder]
        if depth > 1:
            _held[self.folder] = (handle, depth - 1, created)
            return
        del _held[self.folder]
        with contextlib.suppress(OSError):
            os.unlink(self.folder / LOCK_NAME)
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
        if created:
            with contextlib.suppress(OSError):
                self.folder.rmdir()  # only when empty
