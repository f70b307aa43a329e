"""The documentation site (make docs) and the tutorial notebook.

One strict MkDocs build (mkdocs.yml, ``strict: true``) into a temporary folder: it executes
``examples/tutorial.ipynb`` (docs/hooks.py, nbclient, the notebook's own small budgets), so
the notebook runs once and its executed copy (``site/tutorial.ipynb``) is checked here. A
broken link, a missing reference or a docstring warning fails the build and this test.
Skipped without the ``docs`` extras (``pip install -e '.[dev,docs]'``, as make test does).
"""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")
pytest.importorskip("mkdocs_jupyter")
nbformat = pytest.importorskip("nbformat")
jupytext = pytest.importorskip("jupytext")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs") / "site"
    env = {
        **os.environ,
        "NO_MKDOCS_2_WARNING": "1",
        "PYTHONPATH": os.pathsep.join(
            [str(ROOT / "src"), *filter(None, [os.environ.get("PYTHONPATH")])]
        ),
    }
    env.pop("PARAPATH_DOCS_NOTEBOOK", None)  # always the notebook as it is now
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    # A warning's details follow on indented lines (e.g. the pages missing from the nav).
    found = re.findall(r"^(?:WARNING|ERROR).*(?:\n[ \t-].*)*", proc.stderr, flags=re.M)
    assert proc.returncode == 0, "\n".join(found) or proc.stderr[-3000:]
    return out


def test_site_builds_strictly_with_the_api_reference(site):
    pages = {p.relative_to(site).as_posix() for p in site.rglob("*.html")}
    for md in (ROOT / "docs").rglob("*.md"):
        assert md.relative_to(ROOT / "docs").with_suffix(".html").as_posix() in pages
    problem = (site / "api" / "problem.html").read_text(encoding="utf-8")
    assert 'id="parapath.problem.TrajectoryProblem"' in problem
    # The docstrings' Sphinx roles became links, not source text.
    assert ":class:`" not in problem and "autorefs-internal" in problem
    index = (site / "index.html").read_text(encoding="utf-8")
    assert "img/paper_animation.gif" in index and (site / "img" / "paper_animation.gif").is_file()


def test_site_needs_no_network(site):
    for page in site.rglob("*.html"):
        text = page.read_text(encoding="utf-8")
        remote = re.findall(r'<(?:script|link|img)[^>]+(?:src|href)="(https?://[^"]+)"', text)
        assert not remote, (page.name, remote[:3])


def test_tutorial_ran_with_its_plots(site):
    nb = nbformat.read(site / "tutorial.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.execution_count for c in code)  # every cell executed
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 4  # plots inline
    text = "".join(o.get("text", "") for o in outputs)
    assert "feasible on the dense grid: True" in text and "cycles/min" in text
    page = (site / "tutorial.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") >= 4  # rendered into the site


def test_tutorial_pair_is_in_sync():
    """examples/tutorial.py (jupytext percent) and .ipynb hold the same cells."""
    py = jupytext.read(ROOT / "examples" / "tutorial.py")
    nb = nbformat.read(ROOT / "examples" / "tutorial.ipynb", as_version=4)
    assert [(c.cell_type, c.source) for c in py.cells] == [
        (c.cell_type, c.source) for c in nb.cells
    ]
    assert not any(c.get("outputs") for c in nb.cells)  # committed without outputs


def test_api_index_names_every_public_name():
    import parapath

    index = (ROOT / "docs" / "api" / "index.md").read_text(encoding="utf-8")
    missing = [n for n in parapath.__all__ if f"`{n}`" not in index]
    assert not missing


def test_stale_docstring_reference_is_a_warning(caplog):
    """docs/griffe_roles.py: a role naming no parapath object warns (fails --strict); a
    lazy top-level name resolves; a name outside parapath stays inline code."""
    griffe = pytest.importorskip("griffe")
    sys.path.insert(0, str(ROOT / "docs"))
    try:
        import griffe_roles
    finally:
        sys.path.remove(str(ROOT / "docs"))
    pkg = griffe.load("parapath", search_paths=[str(ROOT / "src")])
    obj = pkg["optimizers"]
    pages = {"parapath.optimizers.minimize"}
    lazy = griffe_roles._lazy()
    with caplog.at_level(logging.WARNING, logger="griffe"):
        out = griffe_roles._rewrite(
            obj,
            pkg,
            ":func:`parapath.minimize`, :class:`~numpy.ndarray`, :func:`parapath.no_such`",
            lazy,
            pages,
        )
    assert out.startswith("[`parapath.minimize`][parapath.optimizers.minimize]")
    assert "`ndarray`" in out and "`parapath.no_such`" in out
    assert any("no_such" in r.getMessage() for r in caplog.records)
