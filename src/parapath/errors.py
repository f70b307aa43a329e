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
    """Parse a TOML file; a missing, unreadable or invalid file is a ParapathInputError.

    ``what`` names the file in the message (e.g. ``"robot file"``).
    """
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ParapathInputError(f"{what} '{p}' does not exist") from None
    except IsADirectoryError:
        raise ParapathInputError(f"{what} '{p}' is a directory, not a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParapathInputError(f"{what} '{p}' is not valid TOML: {exc}") from None
