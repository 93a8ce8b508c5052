"""The one exception type that reaches the user as a clear message instead of a traceback."""

from __future__ import annotations


class UserError(Exception):
    """Bad input or a missing prerequisite: the CLI prints the message and exits with status 2.

    The message says what was wrong and what to do; it never needs a traceback to be understood.
    """
