"""Exceptions raised for bad user input.

Every error a user can cause (bad config value, unreachable target, out-of-range angle)
is a :class:`ParapathInputError`, a ``ValueError`` whose message is one line naming the
offending value, the allowed range and what to do. The CLI prints it without a traceback.
"""

from __future__ import annotations

__all__ = ["ParapathInputError"]


class ParapathInputError(ValueError):
    """Bad input from a user: config value, CLI argument or task point."""
