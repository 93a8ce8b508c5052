"""What re-simulating a town sample needs, kept next to the nuScenes tables in `<dataroot>/xhgp-resim/`.

The folder holds the SUMO network, the demand and vehicle types exactly as the recording used them, the
seed and SUMO release (`simulation.json`), and which SUMO agent each nuScenes instance is (`agents.json`).
The devkit never looks at it. A dataroot without it (real nuScenes) simply has no re-simulation.

State snapshots are not kept: SUMO 1.28 does not continue a loaded state exactly (vehicles waiting at the
all-way stop or inside a junction start late by a step or more; measured in docs/resimulation.md), while
replaying the recorded run from its start with the same seed and inputs reproduces it to the FCD's
centimetre precision. Re-simulation therefore replays (see resimulate.py).
"""

from __future__ import annotations

import importlib.metadata
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

from xhgp.errors import UserError
from xhgp.synth.simulate import STEP_S, sumo_options

RESIM_DIR = "xhgp-resim"
FORMAT = 1
NET, ROUTES, VTYPES = "town.net.xml", "demand.rou.xml", "vtypes.add.xml"


def sumo_release() -> str:
    """The installed SUMO release (the eclipse-sumo or libsumo wheel), or "unknown"."""
    for dist in ("eclipse-sumo", "libsumo"):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue
    return "unknown"


@dataclass(frozen=True)
class ResimBundle:
    """An opened `xhgp-resim/` folder.

    folder: the folder itself; seed: SUMO's seed of the recording; sumo_release: the release that recorded
    it; agents: {nuScenes instance token: SUMO vehicle or person id}."""

    folder: Path
    seed: int
    sumo_release: str
    agents: dict[str, str]

    def options(self) -> list[str]:
        """SUMO's command-line options for a replay of the recording (absolute paths)."""
        f = self.folder.resolve()
        return sumo_options(str(f / NET), str(f / ROUTES), str(f / VTYPES), self.seed)

    def sumo_id(self, instance_token: str) -> str | None:
        return self.agents.get(instance_token)


def write_bundle(dataroot: Path, sumo_dir: Path, seed: int, agents: dict[str, str]) -> None:
    """Copy the recording's inputs from `sumo_dir` into `dataroot/xhgp-resim` with its settings and ids."""
    folder = dataroot / RESIM_DIR
    folder.mkdir(parents=True, exist_ok=True)
    for name in (NET, ROUTES, VTYPES):
        shutil.copyfile(sumo_dir / name, folder / name)
    settings = {"format": FORMAT, "seed": seed, "step_s": STEP_S, "sumo_release": sumo_release()}
    (folder / "simulation.json").write_text(json.dumps(settings, indent=1, sort_keys=True) + "\n")
    (folder / "agents.json").write_text(json.dumps(dict(sorted(agents.items())), indent=0) + "\n")


def open_bundle(dataroot: Path | str) -> ResimBundle | None:
    """The dataroot's re-simulation folder, or None when it has none (real nuScenes, an older town).

    A folder that is there but unreadable is a UserError naming the file."""
    folder = Path(dataroot) / RESIM_DIR
    if not folder.is_dir():
        return None
    missing = [
        n for n in (NET, ROUTES, VTYPES, "simulation.json", "agents.json") if not (folder / n).is_file()
    ]
    if missing:
        raise UserError(f"{folder} lacks {', '.join(missing)}: rebuild the dataroot with `xhgp synth`")
    try:
        settings = json.loads((folder / "simulation.json").read_text())
        agents = json.loads((folder / "agents.json").read_text())
        if settings.get("format") != FORMAT or not isinstance(agents, dict):
            raise ValueError(f"format {settings.get('format')!r}, expected {FORMAT}")
        return ResimBundle(folder, int(settings["seed"]), str(settings.get("sumo_release", "unknown")),
                           {str(k): str(v) for k, v in agents.items()})  # fmt: skip
    except (ValueError, KeyError, TypeError) as exc:
        raise UserError(f"{folder} is corrupt ({exc}): rebuild the dataroot with `xhgp synth`") from None
