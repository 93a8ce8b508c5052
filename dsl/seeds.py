"""A scenario or study file's seeds, read in one place: `seed` (the random draws of its edits and sweeps)
and `model_seed` (the run seed of the model's sampling), both 0 when the file does not say."""

from __future__ import annotations

DEFAULT_SEED = 0


def edit_seed_of(data: dict) -> int:
    """The file's `seed`: every random choice of its edits and sweeps draws from it."""
    return int(data.get("seed", DEFAULT_SEED))


def model_seed_of(data: dict) -> int:
    """The file's `model_seed`: the run seed of the model's sampling."""
    return int(data.get("model_seed", DEFAULT_SEED))
