"""MkDocs hook (mkdocs.yml ``hooks``): the tutorial notebook, executed, as a page of the site.

``examples/tutorial.ipynb`` is executed with nbclient (its own small budgets: about half a
minute) into a temporary folder and added to the site as ``tutorial.ipynb``, where
mkdocs-jupyter renders it with its outputs; the executed notebook is also copied into the
site (``site/tutorial.ipynb``, the page's download link), so the tests check its outputs
without running it twice. A cell that raises fails the build.

``PARAPATH_DOCS_NOTEBOOK=path/to/executed.ipynb`` uses that notebook instead of executing
it (quicker while editing the other pages).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "tutorial.ipynb"
_TIMEOUT_S = 600  # per cell
_TMP: list[Path] = []


def execute(src: Path, dest: Path) -> None:
    """Run every cell of the notebook ``src`` in its own folder; write it executed to ``dest``."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(src, as_version=4)
    client = NotebookClient(
        nb,
        timeout=_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(src.parent)}},
    )
    client.execute()
    nbformat.write(nb, dest)


@event_priority(100)  # before mkdocs-jupyter turns the notebook into a page
def on_files(files: Files, config: Any) -> Files:
    tmp = Path(tempfile.mkdtemp(prefix="parapath-docs-"))
    _TMP.append(tmp)
    given = os.environ.get("PARAPATH_DOCS_NOTEBOOK")
    if given:
        shutil.copyfile(given, tmp / "tutorial.ipynb")
    else:
        execute(NOTEBOOK, tmp / "tutorial.ipynb")
    files.append(
        File(
            "tutorial.ipynb",
            src_dir=str(tmp),
            dest_dir=config["site_dir"],
            use_directory_urls=config["use_directory_urls"],
        )
    )
    return files


def _cleanup() -> None:
    while _TMP:
        shutil.rmtree(_TMP.pop(), ignore_errors=True)


def on_post_build(config: Any) -> None:
    _cleanup()


def on_build_error(error: Exception) -> None:
    _cleanup()
