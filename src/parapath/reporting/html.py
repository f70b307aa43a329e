"""Self-contained HTML reports.

:func:`render_report` turns a title, a Markdown introduction and a sequence of
:class:`ReportSection` into ONE HTML page. Every text fragment of a section (paragraphs and notes)
and the introduction is Markdown (CommonMark with tables, rendered by markdown-it-py; raw HTML
is escaped, not passed through). Figures are read from their PNG files and embedded as
base64 ``data:`` URIs, so the page still works when it is moved or mailed alone; each figure also
carries its file name (``data-file`` attribute and caption) so the report can be traced back to
the files on disk. All user text is escaped with :func:`html.escape`.

Output-folder ownership and staging live in :mod:`parapath.reporting.folders`, atomic file
writes in :mod:`parapath.reporting.files`.

This module depends only on the standard library and markdown-it-py (no matplotlib); a report with
:class:`InteractiveFigure` sections inlines plotly.js from the plotly package
(:mod:`parapath.reporting.interactive`), once per page.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from markdown_it import MarkdownIt

from ..core.version import __version__

__all__ = [
    "FigureRef",
    "InteractiveFigure",
    "ReportSection",
    "Table",
    "markdown_html",
    "plotly_js",
    "render_report",
]

# --------------------------------------------------------------------------------------------
# Report model
# --------------------------------------------------------------------------------------------


def _as_str_tuple(values: Iterable[object] | str, what: str) -> tuple[str, ...]:
    """Coerce a single string or an iterable of values into a tuple of strings."""
    if isinstance(values, str):
        return (values,)
    try:
        return tuple(str(v) for v in values)
    except TypeError:
        raise TypeError(f"{what} must be a string or an iterable of strings") from None


@dataclass(frozen=True)
class Table:
    """A table of strings.

    Parameters
    ----------
    columns : tuple of str
        Header cells.
    rows : tuple of tuple of str
        Body rows; each must have ``len(columns)`` cells. Non-string cells are converted with
        :class:`str`; lists are accepted and stored as tuples.
    caption : str, optional
        Caption shown above the table.
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""

    def __post_init__(self) -> None:
        columns = _as_str_tuple(self.columns, "Table.columns")
        if not columns:
            raise ValueError("Table.columns must not be empty")
        rows = tuple(_as_str_tuple(row, "Table row") for row in self.rows)
        for i, row in enumerate(rows):
            if len(row) != len(columns):
                raise ValueError(
                    f"Table row {i} has {len(row)} cells, expected {len(columns)} "
                    f"(columns {columns!r})"
                )
        object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "caption", str(self.caption))

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[object]], caption: str = "") -> Table:
        """Build a table from a list of rows whose first row is the header.

        Parameters
        ----------
        rows : sequence of sequence
            ``rows[0]`` is the header, ``rows[1:]`` the body.
        caption : str, optional
            Table caption.

        Returns
        -------
        Table
        """
        if len(rows) == 0:
            raise ValueError("Table.from_rows needs at least a header row")
        header = tuple(str(c) for c in rows[0])
        body = tuple(tuple(str(c) for c in r) for r in rows[1:])
        return cls(columns=header, rows=body, caption=caption)


@dataclass(frozen=True)
class FigureRef:
    """A figure stored as an image file (normally PNG) to embed in a report.

    Parameters
    ----------
    path : pathlib.Path
        Image file; it is read and embedded as a base64 data URI when the report is rendered.
    caption : str
        Caption shown under the figure (the file name is appended unless the caption is it).
    alt : str, optional
        Alternative text for the image; defaults to the caption.
    """

    path: Path
    caption: str
    alt: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))
        object.__setattr__(self, "caption", str(self.caption))
        object.__setattr__(self, "alt", str(self.alt) if self.alt else str(self.caption))


@dataclass(frozen=True)
class InteractiveFigure:
    """An interactive (plotly) figure to embed in a report.

    Parameters
    ----------
    spec : str
        The figure as plotly JSON (``{"data": [...], "layout": {...}}``), as
        :mod:`parapath.reporting.interactive` makes it.
    caption : str
        Caption shown under the figure.
    height_px : int
        Height of the figure's box, pixels.
    hint : str, optional
        How to use it, shown in brackets after the caption.
    """

    spec: str
    caption: str
    height_px: int = 450
    hint: str = "interactive: drag to zoom, hover for values, double-click to reset"

    def __post_init__(self) -> None:
        object.__setattr__(self, "spec", str(self.spec))
        object.__setattr__(self, "caption", str(self.caption))
        object.__setattr__(self, "height_px", int(self.height_px))
        object.__setattr__(self, "hint", str(self.hint))


@dataclass(frozen=True)
class ReportSection:
    """One ``<section>`` of a report: heading, then paragraphs, tables, figures and code blocks.

    Parameters
    ----------
    heading : str
        Section heading.
    paragraphs : tuple of str, optional
        Markdown fragments shown under the heading (raw HTML in them is escaped).
    tables : tuple of Table, optional
    figures : tuple of FigureRef, optional
    notes : tuple of str, optional
        Markdown fragments shown after the tables and figures (e.g. the caveats under a
        table).
    code : tuple of str, optional
        Preformatted blocks (commands, JSON, logs), shown verbatim.
    interactive : tuple of InteractiveFigure, optional
        Zoomable figures with hover (plotly.js is inlined once per report), after the
        static figures.
    """

    heading: str
    paragraphs: tuple[str, ...] = ()
    tables: tuple[Table, ...] = ()
    figures: tuple[FigureRef, ...] = ()
    code: tuple[str, ...] = ()
    interactive: tuple[InteractiveFigure, ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "heading", str(self.heading))
        object.__setattr__(self, "paragraphs", _as_str_tuple(self.paragraphs, "paragraphs"))
        object.__setattr__(self, "code", _as_str_tuple(self.code, "code"))
        object.__setattr__(self, "notes", _as_str_tuple(self.notes, "notes"))
        tables = (self.tables,) if isinstance(self.tables, Table) else tuple(self.tables)
        figures = (self.figures,) if isinstance(self.figures, FigureRef) else tuple(self.figures)
        for t in tables:
            if not isinstance(t, Table):
                raise TypeError(f"tables must contain Table objects, got {type(t).__name__}")
        for f in figures:
            if not isinstance(f, FigureRef):
                raise TypeError(f"figures must contain FigureRef objects, got {type(f).__name__}")
        object.__setattr__(self, "tables", tables)
        object.__setattr__(self, "figures", figures)
        inter = tuple(self.interactive)
        for g in inter:
            if not isinstance(g, InteractiveFigure):
                raise TypeError(
                    f"interactive must contain InteractiveFigure objects, got {type(g).__name__}"
                )
        object.__setattr__(self, "interactive", inter)


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; line-height: 1.5;
       color: #222; background: #fff; max-width: 60rem; margin: 2rem auto; padding: 0 1rem; }
h1 { font-size: 1.8rem; border-bottom: 2px solid #ccc; padding-bottom: .3rem; }
h2 { font-size: 1.35rem; margin-top: 2.2rem; border-bottom: 1px solid #ddd; }
nav ul { columns: 2; padding-left: 1.2rem; }
table { border-collapse: collapse; margin: 1rem 0; font-size: .92rem; display: block;
        overflow-x: auto; max-width: 100%; }
caption { caption-side: top; text-align: left; font-weight: 600; padding-bottom: .3rem; }
th, td { border: 1px solid #ccc; padding: .25rem .6rem; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
tbody tr:nth-child(even) { background: #fafafa; }
figure { margin: 1.2rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figure.animation img { width: 100%; }
figcaption { font-size: .9rem; color: #444; }
.file { font-family: ui-monospace, Menlo, Consolas, monospace; color: #777; }
pre { background: #f6f8fa; border: 1px solid #e1e4e8; padding: .6rem .8rem; overflow-x: auto;
      font-size: .85rem; }
code { font-family: ui-monospace, Menlo, Consolas, monospace; }
footer { margin-top: 3rem; font-size: .8rem; color: #888; }
""".strip()

_MAGIC_MIME: tuple[tuple[bytes, str], ...] = (
    (b"\x89PNG\r\n\x1a\n", "image/png"),
    (b"\xff\xd8\xff", "image/jpeg"),
    (b"GIF87a", "image/gif"),
    (b"GIF89a", "image/gif"),
)


def _esc(text: str) -> str:
    return html.escape(text, quote=True)


def _slug(text: str, used: set[str]) -> str:
    base = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
    slug, n = base, 2
    while slug in used:
        slug, n = f"{base}-{n}", n + 1
    used.add(slug)
    return slug


def _image_mime(path: Path, data: bytes) -> str:
    for magic, mime in _MAGIC_MIME:
        if data.startswith(magic):
            return mime
    if path.suffix.lower() == ".svg":
        return "image/svg+xml"
    raise ValueError(f"figure file {str(path)!r} is not a PNG, JPEG, GIF or SVG image")


def _data_uri(path: Path) -> str:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"figure file not found: {str(path)!r}") from None
    mime = _image_mime(path, data)
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


@cache
def _markdown_it() -> MarkdownIt:
    """CommonMark with tables; raw HTML escaped (``html=False``), no typographic changes."""
    return MarkdownIt("commonmark", {"html": False}).enable("table")


def markdown_html(text: str) -> str:
    """Render a Markdown fragment as HTML (CommonMark with tables, markdown-it-py).

    Parameters
    ----------
    text : str
        Markdown: paragraphs, lists, inline ``code``, emphasis, links, tables. Raw HTML in
        it is escaped, not passed through.

    Returns
    -------
    str
        The HTML fragment (block elements such as ``<p>``, ``<ul>``, ``<table>``).
    """
    return _markdown_it().render(text.strip()).strip()


def _render_table(table: Table) -> str:
    parts = ["<table>"]
    if table.caption:
        parts.append(f"<caption>{_esc(table.caption)}</caption>")
    head = "".join(f'<th scope="col">{_esc(c)}</th>' for c in table.columns)
    parts.append(f"<thead><tr>{head}</tr></thead>")
    parts.append("<tbody>")
    for row in table.rows:
        parts.append("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in row) + "</tr>")
    parts.append("</tbody></table>")
    return "\n".join(parts)


def _render_figure(fig: FigureRef) -> str:
    name = fig.path.name
    file_span = f'<span class="file">({_esc(name)})</span>'
    if not fig.caption:
        caption = file_span
    elif fig.caption.strip() == name:
        caption = f'<span class="file">{_esc(name)}</span>'
    else:
        caption = f"{_esc(fig.caption)} {file_span}"
    uri = _data_uri(fig.path)
    # An animation (GIF) takes the page width; a still figure keeps its own size at most.
    cls = ' class="animation"' if uri.startswith("data:image/gif") else ""
    return (
        f'<figure{cls} data-file="{_esc(name)}">\n'
        f'<img src="{uri}" alt="{_esc(fig.alt)}">\n'
        f"<figcaption>{caption}</figcaption>\n"
        "</figure>"
    )


#: Class of the ``<script type="application/json">`` elements holding plotly figures.
PLOTLY_CLASS = "parapath-plotly"

# Draws every embedded figure once the page (and the inlined plotly.js) has loaded.
_PLOTLY_BOOT = f"""
document.querySelectorAll("script.{PLOTLY_CLASS}").forEach(function (el) {{
  var spec = JSON.parse(el.textContent);
  Plotly.newPlot(document.getElementById(el.dataset.target), {{data: spec.data,
    layout: spec.layout, frames: spec.frames || [],
    config: {{responsive: true, displaylogo: false}}}});
}});
""".strip()


def _render_interactive(fig: InteractiveFigure, ident: str) -> str:
    # "<" escaped so that no "</script>" can end the element early; still valid JSON.
    spec = fig.spec.replace("<", "\\u003c")
    return (
        f'<figure class="interactive">\n'
        f'<div id="{ident}" style="width:100%;height:{fig.height_px}px"></div>\n'
        f'<script type="application/json" class="{PLOTLY_CLASS}" data-target="{ident}">'
        f"{spec}</script>\n"
        f"<figcaption>{_esc(fig.caption)} ({_esc(fig.hint)})</figcaption>\n</figure>"
    )


def _render_section(section: ReportSection, slug: str) -> str:
    parts = [f'<section id="{slug}">', f"<h2>{_esc(section.heading)}</h2>"]
    parts.extend(markdown_html(p) for p in section.paragraphs)
    parts.extend(_render_table(t) for t in section.tables)
    parts.extend(_render_figure(f) for f in section.figures)
    parts.extend(f'<div class="notes">{markdown_html(n)}</div>' for n in section.notes)
    parts.extend(
        _render_interactive(f, f"{slug}-plot-{i + 1}") for i, f in enumerate(section.interactive)
    )
    parts.extend(f"<pre><code>{_esc(c)}</code></pre>" for c in section.code)
    parts.append("</section>")
    return "\n".join(parts)


def render_report(*, title: str, intro_markdownish: str, sections: Sequence[ReportSection]) -> str:
    """Render a complete, self-contained HTML page.

    Parameters
    ----------
    title : str
        Page title (``<title>`` and ``<h1>``).
    intro_markdownish : str
        Introduction, Markdown (:func:`markdown_html`; raw HTML in it is escaped).
    sections : sequence of ReportSection
        Sections in display order; a table of contents links to them.

    Returns
    -------
    str
        The HTML document. Figures are embedded as base64 ``data:`` URIs (files are read now),
        inline CSS only, no external resources.

    Raises
    ------
    FileNotFoundError
        If a figure file does not exist.
    ValueError
        If a figure file is not a recognised image.
    """
    sections = tuple(sections)
    for s in sections:
        if not isinstance(s, ReportSection):
            raise TypeError(f"sections must contain ReportSection objects, got {type(s).__name__}")
    used: set[str] = set()
    slugs = [_slug(s.heading, used) for s in sections]
    body: list[str] = [f"<h1>{_esc(title)}</h1>"]
    if intro_markdownish.strip():
        body.append(markdown_html(intro_markdownish))
    if len(sections) > 1:
        links = "".join(
            f'<li><a href="#{slug}">{_esc(s.heading)}</a></li>'
            for s, slug in zip(sections, slugs, strict=True)
        )
        body.append(f'<nav aria-label="Contents"><ul>{links}</ul></nav>')
    body.extend(_render_section(s, slug) for s, slug in zip(sections, slugs, strict=True))
    body.append(f"<footer>Generated by parapath {_esc(__version__)}.</footer>")
    head_js = ""
    if any(s.interactive for s in sections):
        head_js = f"<script>{plotly_js()}</script>\n"
        body.append(f"<script>{_PLOTLY_BOOT}</script>")
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{_esc(title)}</title>\n<style>\n{_CSS}\n</style>\n{head_js}</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


@cache
def plotly_js() -> str:
    """The plotly.js bundle shipped with the plotly package (inlined once per report).

    plotly is imported only here, when a report has interactive figures.
    """
    from plotly.offline import get_plotlyjs

    return str(get_plotlyjs())
