"""Where checkpoints are: the shipped ones by name, the default, and what a path names - without torch, so
that checking a file (`xhgp cf check`) stays fast."""

from __future__ import annotations

import errno
import stat
from pathlib import Path

from xhgp.errors import UserError
from xhgp.names import DEFAULT_CHECKPOINT_NAME

CHECKPOINT_DIR = Path(__file__).resolve().parents[1] / "checkpoints"
SHIPPED_CHECKPOINT = CHECKPOINT_DIR / f"{DEFAULT_CHECKPOINT_NAME}.pt"  # the default


def shipped_checkpoints() -> dict[str, Path]:
    """{name: file} of the checkpoints shipped with the package (MODEL.md describes each)."""
    return {p.stem: p for p in sorted(CHECKPOINT_DIR.glob("*.pt"))}


def resolve_checkpoint(path: Path | str | None) -> Path:
    """`path`; a shipped checkpoint's name (`xhgp-town-2026-12`) when no such file exists; or the default
    shipped checkpoint when None (a clear error if there is none yet)."""
    if path is not None:
        path = Path(path)
        shipped = shipped_checkpoints()
        if not path_exists(path) and str(path) in shipped:
            return shipped[str(path)]
        return path
    if not SHIPPED_CHECKPOINT.is_file():
        raise UserError(
            f"no shipped checkpoint at {SHIPPED_CHECKPOINT}: pass --checkpoint (see configs/ and xhgp train)"
        )
    return SHIPPED_CHECKPOINT


def path_exists(path: Path) -> bool:
    """Whether anything is at `path` (False, not an OSError, for a name the filesystem cannot hold)."""
    try:
        return path.exists()
    except OSError:
        return False


def _regular_file(path: Path) -> Path:
    """`path` when it is a regular file; one UserError saying what it is otherwise (torch.load would block on
    a pipe, read a device for ever, or fail on a folder)."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise UserError(f"checkpoint {path} not found") from None
    except OSError as exc:
        longest = max((len(part) for part in path.parts), default=0)
        what = f" (its longest name has {longest} characters)" if exc.errno == errno.ENAMETOOLONG else ""
        raise UserError(f"checkpoint {path}: {exc.strerror}{what}; pass a checkpoint file") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a device, a pipe or a socket)"
        raise UserError(f"checkpoint {path} is {kind}: pass a checkpoint file written by `xhgp train`")
    return path
