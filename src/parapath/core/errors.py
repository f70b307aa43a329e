"""Exceptions raised for bad user input.

Every error a user can cause (bad config value, unreachable target, out-of-range angle)
is a :class:`ParapathInputError`, a ``ValueError`` whose message is one line naming the
offending value, the allowed range and what to do. The CLI prints it without a traceback.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

__all__ = ["ParapathInputError", "read_toml"]


class ParapathInputError(ValueError):
    """Bad input from a user: config value, CLI argument or task point."""


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable, binary, huge or invalid file is a
    ParapathInputError (see :func:`parapath.core.validation.check_input_file`).

    ``what`` names the file in the message (e.g. ``"robot file"``).
    """
    from .validation import check_input_file

    p = Path(path)
    text = check_input_file(p, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParapathInputError(f"{what} '{p}' is not valid TOML: {exc}") from None
