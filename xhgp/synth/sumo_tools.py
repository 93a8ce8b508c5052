"""Locating and running SUMO's binaries (from the `eclipse-sumo` wheel of the `synth` extra)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

from xhgp.errors import UserError

INSTALL_HINT = "install the synth extra: pip install 'xhgp[synth]' (eclipse-sumo and sumolib from PyPI)"


def sumo_binary(name: str) -> str:
    """Absolute path of a SUMO binary (`sumo`, `netconvert`, ...), or a UserError saying how to install it."""
    candidates = []
    try:
        import sumo  # the eclipse-sumo wheel

        candidates.append(Path(os.path.dirname(sumo.__file__)) / "bin" / name)
    except ImportError:
        pass
    candidates.append(Path(sys.executable).parent / name)
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return str(path)
    found = shutil.which(name)
    if found:
        return found
    raise UserError(f"SUMO's `{name}` was not found: {INSTALL_HINT}")


def require_sumolib() -> ModuleType:
    """Import sumolib, or raise a UserError saying how to install it."""
    try:
        import sumolib
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise UserError(f"sumolib is not installed: {INSTALL_HINT}") from exc
    return sumolib


def run_sumo_tool(name: str, args: list[str], cwd: Path) -> None:
    """Run a SUMO binary; a failure becomes a UserError with SUMO's own message."""
    cmd = [sumo_binary(name), *args]
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-8:])
        raise UserError(f"`{name}` failed (exit {proc.returncode}):\n{tail}")
