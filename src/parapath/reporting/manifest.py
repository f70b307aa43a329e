"""Ownership manifests of output folders: what parapath wrote there, and what it did not.

Every output folder parapath writes holds ``.parapath-manifest.json`` listing each file
parapath wrote there with its size and SHA-256 (:func:`write_manifest`);
:func:`scan_output_dir` sorts a folder's entries into parapath's own, unchanged files and
foreign ones. The rules that use them: :mod:`.folders` and ``docs/outputs.md``.

Standard library only.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import ParapathInputError
from ..core.version import __version__
from .files import atomic_write_text

__all__ = [
    "MANIFEST_NAME",
    "STAGING_MARKER",
    "FolderScan",
    "add_to_manifest",
    "nearest_manifest_folder",
    "output_files",
    "scan_output_dir",
    "write_manifest",
]

#: The ownership manifest in every output folder.
MANIFEST_NAME = ".parapath-manifest.json"
#: The marker in every staging folder (``.NAME.partial-*``, ``.NAME.old-*``).
STAGING_MARKER = ".parapath-staging.json"
_MANIFEST_FORMAT = "parapath-manifest/1"
_MARKER_FORMAT = "parapath-staging/1"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_json(path: Path) -> dict | None:
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > (16 << 20):
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):  # RecursionError: nested 10^5 deep
        return None
    return data if isinstance(data, dict) else None


def _manifest_files(folder: Path) -> dict[str, tuple[int, str]] | None:
    data = _read_json(folder / MANIFEST_NAME)
    if data is None or data.get("format") != _MANIFEST_FORMAT:
        return None
    files = data.get("files")
    if not isinstance(files, dict):
        return None
    out = {}
    for rel, rec in files.items():
        if not (isinstance(rec, dict) and isinstance(rec.get("size"), int)):
            return None
        if not isinstance(rec.get("sha256"), str):
            return None
        out[str(rel)] = (rec["size"], rec["sha256"])
    return out


def output_files(folder: str | os.PathLike[str]) -> list[Path]:
    """The files an output folder will hold once written: every file under ``folder``
    (relative, sorted) but the staging marker, plus the manifest."""
    root = Path(folder)
    files = [p.relative_to(root) for p in root.rglob("*") if p.is_file()]
    return sorted({*(f for f in files if f.name != STAGING_MARKER), Path(MANIFEST_NAME)})


def write_manifest(folder: str | os.PathLike[str]) -> Path:
    """List every file under ``folder`` (size, SHA-256) in its manifest; returns its path."""
    root = Path(folder)
    files = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root).as_posix()
        if path.is_file() and rel not in (MANIFEST_NAME, STAGING_MARKER):
            files[rel] = {"size": path.stat().st_size, "sha256": _sha256(path)}
    data = {
        "format": _MANIFEST_FORMAT,
        "parapath": __version__,
        "note": "files parapath wrote here; parapath replaces only these, and only unchanged",
        "files": files,
    }
    return atomic_write_text(root / MANIFEST_NAME, json.dumps(data, indent=2) + "\n")


def nearest_manifest_folder(path: str | os.PathLike[str]) -> Path | None:
    """The nearest folder above ``path`` that holds a valid manifest, or None."""
    for folder in Path(path).resolve().parents:
        if _manifest_files(folder) is not None:
            return folder
    return None


def add_to_manifest(folder: str | os.PathLike[str], files: Iterable[str | os.PathLike]) -> Path:
    """List ``files`` (inside ``folder``) in its existing manifest, keeping the other entries.

    For a file parapath writes into a finished output folder (``parapath animate``), so
    that a later run may replace the folder or the file.

    Raises
    ------
    ParapathInputError
        If ``folder`` has no valid manifest or a file is not inside it.
    """
    root = Path(folder).resolve()
    data = _read_json(root / MANIFEST_NAME)
    if data is None or _manifest_files(root) is None:
        raise ParapathInputError(f"'{folder}' has no valid {MANIFEST_NAME} to add files to")
    for f in files:
        p = Path(f).resolve()
        if root not in p.parents or not p.is_file():
            raise ParapathInputError(f"'{f}' is not a file inside '{folder}'")
        data["files"][p.relative_to(root).as_posix()] = {
            "size": p.stat().st_size,
            "sha256": _sha256(p),
        }
    return atomic_write_text(root / MANIFEST_NAME, json.dumps(data, indent=2) + "\n")


@dataclass(frozen=True)
class FolderScan:
    """What an existing output folder holds.

    Attributes
    ----------
    ours : list of str
        Relative paths of the files parapath wrote and that are unchanged (the manifest
        included).
    foreign : list of str
        Relative paths of every other entry (folders end with ``/``).
    """

    ours: list[str]
    foreign: list[str]


def _is_marker(path: Path) -> bool:
    data = _read_json(path)
    return data is not None and data.get("format") == _MARKER_FORMAT


def scan_output_dir(folder: str | os.PathLike[str]) -> FolderScan:
    """Sort the entries of an existing folder into parapath's own and foreign ones."""
    root = Path(folder)
    manifest = _manifest_files(root)
    listed = manifest or {}
    ours: list[str] = []
    foreign: list[str] = []

    def walk(d: Path) -> bool:
        """Scan d; True if it holds only our files (and at least one)."""
        only_ours, any_ours = True, False
        with os.scandir(d) as it:
            entries = sorted(it, key=lambda e: e.name)
        for e in entries:
            p = Path(e.path)
            rel = p.relative_to(root).as_posix()
            if e.is_symlink():
                foreign.append(rel)
                only_ours = False
            elif e.is_dir():
                if walk(p):
                    any_ours = True
                else:
                    only_ours = False
            elif e.is_file() and rel == MANIFEST_NAME and manifest is not None:
                ours.append(rel)
                any_ours = True
            elif e.is_file() and rel == STAGING_MARKER and _is_marker(p):
                ours.append(rel)
            elif e.is_file() and rel in listed and _unchanged(p, listed[rel]):
                ours.append(rel)
                any_ours = True
            else:
                foreign.append(rel)
                only_ours = False
        if not any_ours and d != root:
            if not entries:
                foreign.append(d.relative_to(root).as_posix() + "/")
            return False
        return only_ours

    if root.is_dir():
        walk(root)
    return FolderScan(ours, foreign)


def _unchanged(path: Path, record: tuple[int, str]) -> bool:
    size, digest = record
    try:
        return path.stat().st_size == size and _sha256(path) == digest
    except OSError:
        return False
