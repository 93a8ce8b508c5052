"""The towns the project's configs and study files read, and the command that makes each (`xhgp synth`):
a missing dataroot of one of these names is answered with its command."""

from __future__ import annotations

from pathlib import Path

_SCENES = "--mini-train-scenes 0 --mini-val-scenes 0"
TOWN_COMMANDS = {
    "town-train": "xhgp synth --out data/town-train --seed 1 --train-scenes 80 --train-val-scenes 12 "
    f"--val-scenes 24 {_SCENES}",
    "town-heldout": "xhgp synth --out data/town-heldout --layout heldout --seed 11 --train-scenes 0 "
    f"--train-val-scenes 0 --val-scenes 24 {_SCENES}",
    "town-grid3x4": "xhgp synth --out data/town-grid3x4 --layout grid-3x4 --seed 21 --train-scenes 60 "
    f"--train-val-scenes 0 --val-scenes 0 {_SCENES}",
}


def making_command(root: Path) -> str | None:
    """The command that makes a project town at `root` (its folder name decides), None for other folders."""
    command = TOWN_COMMANDS.get(root.name)
    if command is None:
        return None
    return command.replace(f"--out data/{root.name}", f"--out {root}")
