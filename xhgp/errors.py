"""The one exception type that reaches the user as a clear message instead of a traceback."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class UserError(Exception):
    """Bad input or a missing prerequisite: the CLI prints the message and exits with status 2.

    The message says what was wrong and what to do; it never needs a traceback to be understood.
    """


def suggest(word: str, options: Iterable[str]) -> str | None:
    """The closest of `options` to `word`, if any is close (for "did you mean ...?")."""
    match = difflib.get_close_matches(str(word), [str(o) for o in options], n=1, cutoff=0.6)
    return match[0] if match else None
