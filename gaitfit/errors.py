"""User-facing errors.

Every problem caused by the user's input (a bad file, bad parameters, data that cannot
support a fit) raises :class:`GaitfitError`.  The CLI turns it into one line on stderr,
``gaitfit: error: <message>``, and a non-zero exit (DESIGN.md, "Errors").  Messages say
what is wrong *and* what to do about it.
"""

from __future__ import annotations

__all__ = ["GaitfitError", "GaitfitWarning"]


class GaitfitError(ValueError):
    """Bad input: the message is shown to the user verbatim after ``gaitfit: error:``."""


class GaitfitWarning(UserWarning):
    """Something the data cannot support (an index not identifiable, a short recording)."""
