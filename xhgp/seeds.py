"""Every derived seed of the project, derived one way: `derived_seed(*parts)`, a 63-bit integer from sha256 of
the parts (ints and strings, joined by "/" after an "xhgp/" prefix). The same on every machine, process and
Python version (no `hash()` salt). Each use starts with its own tag and has a fixed number of parts.

Used by the model's per-sample random streams (`xhgp.model.streams`), the DSL's edit and sweep draws, a
study's bootstrap, the counterfactual training data's variant choice and the explanations' random control.
"""

from __future__ import annotations

import hashlib


def derived_seed(*parts: int | str) -> int:
    """A 63-bit seed from `parts` (ints and strings; a bool or float is a programming error)."""
    for part in parts:
        if isinstance(part, bool) or not isinstance(part, (int, str)):
            raise TypeError(f"seed parts are ints and strings, found {part!r}")
    digest = hashlib.sha256(("xhgp/" + "/".join(str(p) for p in parts)).encode()).digest()
    return int.from_bytes(digest[:8], "little") & (2**63 - 1)
