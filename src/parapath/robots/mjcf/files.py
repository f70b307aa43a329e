"""The files of an MJCF model: checks before MuJoCo reads them, and the list of them all.

Limits (``docs/outputs.md``, "Limits"): a CAD export with inline vertex data is far larger
than a config, so an MJCF file (the main file and every ``<include>``d one) may have up to
:data:`MAX_MJCF_BYTES`, and the model at most :data:`MAX_MJCF_ELEMENTS` XML elements in all
its files (a mechanism has tens to thousands). A document type declaration (``<!DOCTYPE``,
``<!ENTITY``) is refused: MuJoCo's parser does not expand entities, and refusing them keeps
an entity-expansion bomb ("billion laughs") away from every XML parser that reads the file.
Meshes, textures and height fields are binary files MuJoCo reads itself; they are listed
(:func:`mjcf_input_files`, for a sweep's run key) but not size-limited here.

Standard library only.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

from ...core.errors import ParapathInputError

__all__ = ["MAX_MJCF_BYTES", "MAX_MJCF_ELEMENTS", "check_mjcf_file", "mjcf_input_files"]

#: Largest MJCF file, bytes (each file, the main one and every included one).
MAX_MJCF_BYTES = 64 << 20
#: Most XML elements of a model, over all its files.
MAX_MJCF_ELEMENTS = 1_000_000
#: Most files a model may include (nested includes count).
_MAX_INCLUDES = 1000
_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
#: Asset elements and their file attributes, with the compiler folder each is relative to.
_ASSET_FILES = {
    "mesh": (("file",), "meshdir"),
    "skin": (("file",), "meshdir"),
    "hfield": (("file",), "assetdir"),
    "texture": (
        ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"),
        "texturedir",
    ),
}


def _parse(path: Path, what: str) -> ET.Element:
    from ...core.validation import check_regular_file

    st = check_regular_file(path, what, "MJCF (XML)")
    if st.st_size > MAX_MJCF_BYTES:
        raise ParapathInputError(
            f"{what} '{path}' has {st.st_size} bytes, over the {MAX_MJCF_BYTES} allowed for "
            "an MJCF file (is it the right file?)"
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ParapathInputError(f"{what} '{path}' cannot be read: {exc.strerror}") from None
    if _DTD.search(data):
        raise ParapathInputError(
            f"{what} '{path}' declares a document type or entities (<!DOCTYPE / <!ENTITY): "
            "MJCF files have none; remove the declaration"
        )
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise ParapathInputError(f"{what} '{path}' is not valid XML: {exc}") from None


def _walk(path: Path) -> tuple[list[ET.Element], list[Path]]:
    """The roots of the model's files and the files, main file first (includes resolved
    relative to the main file's folder, as MuJoCo does)."""
    main = path.resolve()
    roots, files = [_parse(main, "MJCF file")], [main]
    n_elements = 0
    k = 0
    while k < len(roots):
        for el in roots[k].iter():
            n_elements += 1
            if el.tag == "include" and el.get("file"):
                inc = (main.parent / el.get("file", "")).resolve()
                if inc in files:
                    continue  # MuJoCo refuses repeated includes itself, naming them
                if len(files) > _MAX_INCLUDES:
                    raise ParapathInputError(
                        f"MJCF file '{main}' includes over {_MAX_INCLUDES} files"
                    )
                roots.append(_parse(inc, f"MJCF file {main.name}: included file"))
                files.append(inc)
        if n_elements > MAX_MJCF_ELEMENTS:
            raise ParapathInputError(
                f"MJCF file '{main}' has over {MAX_MJCF_ELEMENTS} XML elements (with its "
                "included files): is it the right file?"
            )
        k += 1
    return roots, files


def check_mjcf_file(path: str | os.PathLike[str]) -> Path:
    """Check an MJCF file and its included files before MuJoCo reads them.

    Returns
    -------
    Path
        The resolved path.

    Raises
    ------
    ParapathInputError
        A missing file, a folder, a device or pipe, a file over :data:`MAX_MJCF_BYTES`, a
        model over :data:`MAX_MJCF_ELEMENTS` elements, a DTD or entity declaration, invalid
        XML: one line naming the file.
    """
    return _walk(Path(path))[1][0]


def mjcf_input_files(path: str | os.PathLike[str]) -> list[Path]:
    """Every file a model reads: the MJCF file, its included files, and the meshes,
    skins, textures and height fields they name (absolute, or relative to the compiler's
    ``meshdir`` / ``texturedir`` / ``assetdir``, themselves relative to the main file's
    folder). Files that do not exist are listed all the same (MuJoCo then refuses them)."""
    roots, files = _walk(Path(path))
    base = files[0].parent
    dirs: dict[str, str] = {}
    for root in roots:
        for comp in root.iter("compiler"):
            for key in ("meshdir", "texturedir", "assetdir"):
                if comp.get(key) is not None:
                    dirs.setdefault(key, comp.get(key, ""))
    out = list(files)
    for root in roots:
        for el in root.iter():
            spec = _ASSET_FILES.get(el.tag)
            if spec is None:
                continue
            attrs, dir_key = spec
            folder = dirs.get(dir_key, dirs.get("assetdir", ""))
            for a in attrs:
                name = el.get(a)
                if name:
                    p = Path(name)
                    p = p if p.is_absolute() else base / folder / p
                    if p.resolve() not in out:
                        out.append(p.resolve())
    return out
