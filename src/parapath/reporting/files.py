"""Atomic file writes: a file is either its old content or its whole new content.

:func:`atomic_write_bytes` / :func:`atomic_write_text` write the data to a temporary file in
the destination directory, which then replaces the destination with :func:`os.replace`. On
any error the temporary file is removed and an existing destination is left untouched.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text"]

_DEFAULT_FILE_MODE = 0o644


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    The bytes are written to a temporary file in the same directory as ``path`` (so the final
    :func:`os.replace` is an atomic rename on the same file system), flushed and fsynced, then
    moved over ``path``. Missing parent directories are created.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file.
    data : bytes
        Content to write (any bytes-like object: ``bytes``, ``bytearray``, ``memoryview``).

    Returns
    -------
    pathlib.Path
        The destination path.

    Raises
    ------
    TypeError
        If ``data`` is not bytes-like.
    OSError
        If the file cannot be written or moved into place. In every error case the temporary file
        is removed and a pre-existing ``path`` keeps its previous content.
    """
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    try:
        mode = dest.stat().st_mode & 0o777
    except FileNotFoundError:
        mode = _DEFAULT_FILE_MODE
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, mode)
        os.replace(tmp_name, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    return dest


def atomic_write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`).

    Parameters
    ----------
    path : str or os.PathLike
        Destination file.
    text : str
        Content to write.
    encoding : str, optional
        Text encoding, UTF-8 by default.

    Returns
    -------
    pathlib.Path
        The destination path.
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")
    return atomic_write_bytes(path, text.encode(encoding))
