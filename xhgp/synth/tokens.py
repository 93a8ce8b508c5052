"""Deterministic nuScenes-style tokens: 32 hex characters (md5), never an underscore."""

from __future__ import annotations

import hashlib


def make_token(*parts: object) -> str:
    """The same parts always give the same token; the devkit splits challenge tokens on `_`, hex has none."""
    return hashlib.md5("/".join(str(p) for p in parts).encode()).hexdigest()
