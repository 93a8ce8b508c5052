"""The scenario files that ship with the project (`scenarios/` next to the packages)."""

from __future__ import annotations

from pathlib import Path

from xhgp.errors import UserError

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"
GROUPS = ("paper", "robustness", "examples")


def shipped_scenarios(*groups: str) -> list[Path]:
    """The runnable scenario files of the groups (default all), sorted; files named base.yaml are only
    extended by others and are left out."""
    if not SCENARIOS_DIR.is_dir():
        raise UserError(
            f"the shipped scenarios are not at {SCENARIOS_DIR}: run from a checkout (pip install -e .)"
        )
    files = []
    for group in groups or GROUPS:
        files += sorted(p for p in (SCENARIOS_DIR / group).glob("*.yaml") if p.name != "base.yaml")
    return files
