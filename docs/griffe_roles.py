"""Griffe extension (mkdocs.yml): the Sphinx roles of parapath's docstrings as autorefs links.

The numpydoc docstrings cross-reference with Sphinx roles (:class:`~parapath.problem.Task`,
:func:`minimize`, :meth:`TrajectoryProblem.evaluate`), which Markdown shows as source. This
extension rewrites each role, once the package is loaded, into an autorefs link
``[`Task`][parapath.problem.Task]``, resolving names relative to the documented object as
Python would (``parapath.minimize``, a lazy top-level name, as ``parapath.optimizers.minimize``).
A target inside parapath that does not exist is a warning (so ``mkdocs build --strict``
fails on a stale reference); one that exists but has no page (a private module, a private
attribute), or one outside parapath (numpy, matplotlib), stays inline code. It also turns a reST
``.. math::`` block into ``$$ ... $$`` and ``Example::`` into ``Example:``. The pages are the
``::: identifier`` lines of ``docs/api/*.md`` with their public members.
"""

from __future__ import annotations

import importlib
import logging
import re
from pathlib import Path
from typing import Any

import griffe

_LOG = logging.getLogger("griffe")
_ROLE = re.compile(
    r":(?:py:)?(?:class|func|meth|mod|attr|data|obj|exc|const):"
    r"`(?P<tilde>~?)(?P<name>[^`<]+?)(?:\s*<(?P<target>[^>]+)>)?`"
)
_MATH = re.compile(
    r"^(?P<indent>[ \t]*)\.\. math::\n\n(?P<body>(?:(?P=indent)[ \t]+.*\n?|\n)+)", re.M
)
_ROOT = "parapath"
_API = Path(__file__).resolve().parent / "api"


def _lazy() -> dict[str, str]:
    """parapath's lazy top-level names (PEP 562) -> the modules that define them."""
    return dict(getattr(importlib.import_module(_ROOT), "_LAZY", {}))


def _public(name: str) -> bool:
    return not name.startswith("_")


def _documented(pkg: griffe.Module) -> set[str]:
    """Paths with an anchor on the API pages: each ``::: root`` and its public members."""
    out: set[str] = set()

    def add(obj: Any, depth: int) -> None:
        out.add(obj.path)
        if obj.is_alias:
            try:
                out.add(obj.final_target.path)
                obj = obj.final_target
            except (griffe.AliasResolutionError, griffe.CyclicAliasError):
                return
        if depth == 0:
            return
        exports = obj.exports if obj.is_module else None
        for name, member in obj.members.items():
            if not _public(name) or (exports is not None and name not in exports):
                continue
            if obj.is_module and member.is_module and exports is None:
                continue  # a submodule has its own ::: line when it is documented
            add(member, depth - 1)

    for page in sorted(_API.glob("*.md")):
        for line in page.read_text(encoding="utf-8").splitlines():
            if line.startswith("::: "):
                root = line[4:].strip()
                obj = pkg if root == _ROOT else pkg[root.removeprefix(_ROOT + ".")]
                add(obj, 3)
    return out


def _exists(pkg: griffe.Module, path: str) -> bool:
    if path == _ROOT:
        return True
    try:
        pkg[path.removeprefix(_ROOT + ".")]
    except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return False
    return True


def _resolve(
    obj: griffe.Object, pkg: griffe.Module, name: str, lazy: dict[str, str]
) -> tuple[str | None, bool]:
    """(full path or None, whether the name points into parapath)."""
    name = re.sub(r"\s+", "", name)
    if name.startswith("."):  # Sphinx: relative to the enclosing modules, nearest first
        name = name.lstrip(".")
        scope: Any = obj.module
        while scope is not None:
            if _exists(pkg, f"{scope.path}.{name}"):
                return f"{scope.path}.{name}", True
            scope = scope.parent
    top = name.removeprefix(_ROOT + ".")
    if top in lazy:
        name = f"{_ROOT}.{lazy[top]}.{top}"
    if name == _ROOT or name.startswith(_ROOT + "."):
        return (name if _exists(pkg, name) else None), True
    head, _, rest = name.partition(".")
    scope = obj
    while scope is not None:
        try:
            full = scope.resolve(head)
        except (griffe.NameResolutionError, KeyError, ValueError, griffe.AliasResolutionError):
            full = None
        if full is not None:
            path = f"{full}.{rest}" if rest else full
            if not path.startswith(_ROOT + ".") and path != _ROOT:
                return None, False
            return (path if _exists(pkg, path) else None), True
        scope = scope.parent
    return None, False


def _rewrite(
    obj: griffe.Object, pkg: griffe.Module, text: str, lazy: dict[str, str], pages: set[str]
) -> str:
    def link(m: re.Match[str]) -> str:
        name = re.sub(r"\s+", "", m.group("target") or m.group("name"))
        shown = m.group("name").strip() if m.group("target") else name.lstrip(".~")
        if m.group("tilde"):
            shown = shown.rsplit(".", 1)[-1]
        path, inside = _resolve(obj, pkg, name, lazy)
        if path is None:
            if inside:
                _LOG.warning("%s: reference to %r, which does not exist", obj.path, name)
            return f"`{shown}`"
        return f"[`{shown}`][{path}]" if path in pages else f"`{shown}`"

    text = _MATH.sub(lambda m: f"$$\n{m.group('body').strip()}\n$$\n\n", text)
    text = re.sub(r"(\S)::\n", r"\1:\n", text)  # reST "Example::" before a literal block
    return _ROLE.sub(link, text)


def _walk(obj: griffe.Object) -> Any:
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _walk(member)  # type: ignore[arg-type]


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every docstring of the package into autorefs links."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        if pkg.name != _ROOT:
            return
        lazy, pages = _lazy(), _documented(pkg)
        for obj in _walk(pkg):
            if obj.docstring is not None:
                obj.docstring.value = _rewrite(obj, pkg, obj.docstring.value, lazy, pages)
