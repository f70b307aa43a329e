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
    """Parse a TOML file; a missing, unreadable, binary, huge, too deeply nested or invalid
    file is a ParapathInputError (see :func:`parapath.core.validation.check_input_file`).

    ``what`` names the file in the message (e.g. ``"robot file"``).
    """
    from .validation import MAX_NESTING, check_input_file, check_nesting

    p = Path(path)
    text = check_input_file(p, what)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParapathInputError(f"{what} '{p}' is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise ParapathInputError(
            f"{what} '{p}' nests tables or arrays over {MAX_NESTING} levels deep: is it the "
            "right file?"
        ) from None
    check_nesting(data, f"{what} '{p}'")
    return data
