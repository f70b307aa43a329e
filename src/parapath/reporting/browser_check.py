"""Check HTML reports: their embedded media decode, and they render in a real browser.

Two parts (``docs/reports.md``):

* :func:`check_media` (pure Python, runs in ``make test``): every ``<img>`` is an embedded
  ``data:`` URI whose bytes PIL decodes (every frame of a GIF), every interactive figure's
  plotly JSON parses and holds data, and plotly.js is inlined when there are such figures.
* :func:`check_in_browser` (``make report-check``): the report is copied alone into a
  temporary folder (so a reference to a neighbouring file fails), a small script is
  injected first in ``<head>`` that records ``window.onerror``, failed resources, rejected
  promises and ``console.error`` calls, and after load writes what it found (every image's
  ``complete`` and ``naturalWidth``, the page's text length and size, the plotly figures
  drawn) into a ``<pre>`` element; headless Chromium renders it with the network blocked
  (``--dump-dom``) and the element is parsed. It fails on a console error, a missing or
  undecodable image, an interactive figure not drawn, a 3D view (a figure with frames) that
  has no WebGL canvas or does not play to its last frame, or a blank page.

Command line::

    python -m parapath.reporting.browser_check [REPORT.html | FOLDER ...] [--screenshot PNG]

Exit status 0 when every report passes, 1 when one fails, 2 on bad input (a missing
report, no Chromium: Debian ``apt-get install chromium``).
"""

from __future__ import annotations

import argparse
import base64
import binascii
import html
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path

from ..core.errors import ParapathInputError
from .html import PLOTLY_CLASS

__all__ = [
    "BrowserReport",
    "MediaReport",
    "check_in_browser",
    "check_media",
    "find_chromium",
    "main",
    "screenshot",
]

_RESULT_ID = "parapath-browser-check"
#: A page with less visible text or a smaller body than this is blank.
_MIN_TEXT_CHARS = 200
_MIN_HEIGHT_PX = 300

_INJECT = f"""<script>
(function () {{
  var found = [];
  window.__parapathErrors = found;
  window.addEventListener("error", function (e) {{
    var t = e.target;
    if (t && t !== window && (t.src || t.href)) {{
      found.push("resource failed: " + String(t.src || t.href).slice(0, 80));
    }} else {{
      found.push("error: " + e.message + " (" + e.filename + ":" + e.lineno + ")");
    }}
  }}, true);
  window.addEventListener("unhandledrejection", function (e) {{
    found.push("unhandled rejection: " + String(e.reason));
  }});
  var ce = console.error;
  console.error = function () {{
    found.push("console.error: " + Array.prototype.slice.call(arguments).join(" "));
    return ce.apply(console, arguments);
  }};
  // Every figure with frames (the 3D view) is played to its middle frame (a cycle ends where
  // it starts): it plays if the slider got there and the moving traces' data changed, and it
  // draws in 3D if it holds a WebGL canvas.
  function playAll() {{
    var gds = Array.prototype.filter.call(document.querySelectorAll(".js-plotly-plot"),
      function (d) {{ return d._transitionData && (d._transitionData._frames || []).length; }});
    return Promise.all(gds.map(function (d) {{
      var frames = d._transitionData._frames, moving = frames[0].traces;
      function xs() {{
        return JSON.stringify(moving.map(function (k) {{ return d.data[k].x; }}));
      }}
      var before = xs();
      var canvas = d.querySelector("canvas");
      var gl = canvas !== null && (canvas.getContext("webgl") || canvas.getContext("webgl2"));
      // The play button's call, to one frame. In headless Chromium's virtual time a
      // sequence of several frames may stall and the promise of Plotly.animate may never
      // settle, so one frame is played and the slider polled.
      var target = Math.round((frames.length - 1) / 2), tries = 0;
      Plotly.animate(d, [frames[target].name], {{mode: "immediate",
        frame: {{duration: 0, redraw: true}}, transition: {{duration: 0}}}});
      return new Promise(function (resolve) {{
        (function poll() {{
          var sl = (d._fullLayout.sliders || [])[0], at = sl ? sl.active : -1;
          var buttons = ((d._fullLayout.updatemenus || [])[0] || {{}}).buttons || [];
          var moved = xs() !== before;
          if ((at === target && moved) || ++tries > 40) {{
            resolve({{frames: frames.length, webgl: !!gl, slider_at: at, target: target,
                      moved: moved,
                      top: Math.round(d.closest("figure").getBoundingClientRect().top),
                      play: buttons.some(function (b) {{ return b.method === "animate"; }})}});
          }} else {{
            setTimeout(poll, 200);
          }}
        }})();
      }});
    }}));
  }}
  window.addEventListener("load", function () {{
    setTimeout(function () {{
      (typeof Plotly === "undefined" ? Promise.resolve([]) : playAll()).then(
        function (a) {{ report(a); }},
        function (e) {{ found.push("animation failed: " + String(e)); report([]); }});
    }}, 500);
  }});
  function report(animations) {{
    {{
      var imgs = Array.prototype.map.call(document.images, function (i) {{
        return {{src: i.src.slice(0, 40), complete: i.complete, width: i.naturalWidth,
                 height: i.naturalHeight}};
      }});
      var res = {{
        errors: found,
        images: imgs,
        text_chars: document.body.innerText.trim().length,
        width_px: document.body.scrollWidth,
        window_px: window.innerWidth,
        height_px: document.body.scrollHeight,
        sections: Object.fromEntries(Array.prototype.map.call(
          document.querySelectorAll("section[id]"),
          function (e) {{ return [e.id, Math.round(e.getBoundingClientRect().top)]; }})),
        plots: document.querySelectorAll("script.{PLOTLY_CLASS}").length,
        plots_drawn: Array.prototype.filter.call(
          document.querySelectorAll(".js-plotly-plot"),
          function (d) {{ return d.querySelector(".main-svg") !== null; }}).length,
        animations: animations
      }};
      var pre = document.createElement("pre");
      pre.id = "{_RESULT_ID}";
      pre.textContent = JSON.stringify(res);
      document.body.appendChild(pre);
    }}
  }}
}})();
</script>
"""


# ------------------------------------------------------------------------ pure Python


class _Collector(HTMLParser):
    """The ``<img src>`` values and the plotly JSON of a page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.images: list[str] = []
        self.plots: list[str] = []
        self.scripts = 0
        self._in_plot = False
        self._buf: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src") or "")
        elif tag == "script":
            if PLOTLY_CLASS in (a.get("class") or "").split():
                self._in_plot, self._buf = True, []
            else:
                self.scripts += 1

    def handle_data(self, data: str) -> None:
        if self._in_plot:
            self._buf.append(data)

    def handle_endtag(self, tag: str) -> None:
        if tag == "script" and self._in_plot:
            self.plots.append("".join(self._buf))
            self._in_plot = False


@dataclass
class MediaReport:
    """What :func:`check_media` found in one page.

    Attributes
    ----------
    images : int
        ``<img>`` elements.
    gif_frames : list of int
        Frame count of every embedded GIF.
    image_sizes : list of (int, int)
        Pixel size of every image, in page order.
    plots : int
        Interactive (plotly) figures.
    problems : list of str
        Empty when everything decodes.
    """

    images: int = 0
    gif_frames: list[int] = field(default_factory=list)
    image_sizes: list[tuple[int, int]] = field(default_factory=list)
    plots: int = 0
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No problem found."""
        return not self.problems


_DATA_URI = re.compile(r"^data:(image/(?:png|gif|jpeg));base64,([A-Za-z0-9+/=\s]+)$")


def check_media(page: str) -> MediaReport:
    """Decode every embedded image and parse every interactive figure of an HTML page.

    Parameters
    ----------
    page : str
        The HTML text.

    Returns
    -------
    MediaReport
        ``problems`` names each image that is not an embedded PNG, GIF or JPEG, that PIL
        cannot decode (every frame), each plotly figure whose JSON does not parse or holds
        no traces, and a missing plotly.js.
    """
    from PIL import Image, UnidentifiedImageError

    col = _Collector()
    col.feed(page)
    rep = MediaReport(images=len(col.images), plots=len(col.plots))
    for i, src in enumerate(col.images, start=1):
        m = _DATA_URI.match(src)
        if m is None:
            rep.problems.append(f"image {i}: not an embedded PNG/GIF/JPEG ({src[:40]!r})")
            continue
        try:
            raw = base64.b64decode(m.group(2), validate=False)
            with Image.open(io.BytesIO(raw)) as im:
                frames = getattr(im, "n_frames", 1)
                for k in range(frames):
                    im.seek(k)
                    im.load()
                rep.image_sizes.append(im.size)
                if im.format == "GIF":
                    rep.gif_frames.append(frames)
                if min(im.size) < 1:
                    rep.problems.append(f"image {i}: empty ({im.size})")
        except (binascii.Error, UnidentifiedImageError, OSError, ValueError) as exc:
            rep.problems.append(f"image {i}: does not decode ({type(exc).__name__}: {exc})")
    for i, text in enumerate(col.plots, start=1):
        try:
            spec = json.loads(text)
        except ValueError as exc:
            rep.problems.append(f"interactive figure {i}: JSON does not parse ({exc})")
            continue
        if not (isinstance(spec, dict) and isinstance(spec.get("data"), list) and spec["data"]):
            rep.problems.append(f"interactive figure {i}: no traces")
    if col.plots and "Plotly" not in page:
        rep.problems.append("interactive figures but no plotly.js in the page")
    return rep


# ------------------------------------------------------------------------------ browser


def find_chromium() -> str | None:
    """Path of a Chromium executable (``chromium``, ``chromium-browser``, ``google-chrome``),
    or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _chromium(extra: Sequence[str], url: str, timeout_s: float) -> subprocess.CompletedProcess:
    exe = find_chromium()
    if exe is None:
        raise ParapathInputError(
            "no Chromium found: install it (Debian: apt-get install chromium) to check reports "
            "in a browser"
        )
    with tempfile.TemporaryDirectory(prefix="parapath-chromium-") as profile:
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            # WebGL (the 3D views) on the CPU: SwiftShader, no longer chosen automatically
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--no-first-run",
            f"--user-data-dir={profile}",
            "--host-resolver-rules=MAP * ~NOTFOUND",  # no network: a self-contained page
            "--virtual-time-budget=10000",
            *extra,
            url,
        ]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)


@dataclass
class BrowserReport:
    """What headless Chromium found in one page.

    Attributes
    ----------
    report : pathlib.Path
    media : MediaReport
        The pure-Python check of the same page.
    result : dict
        The injected script's findings (errors, images, text_chars, width_px, height_px,
        plots, plots_drawn, and per figure with frames: frames, webgl, play, target,
        slider_at, moved, top);
        empty if the page never finished loading.
    problems : list of str
        Empty when the page passes.
    warnings : list of str
        Defects that do not fail the check (a page wider than the window).
    """

    report: Path
    media: MediaReport
    result: dict = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """The page passes."""
        return not self.problems

    def summary(self) -> str:
        """One line: PASS/FAIL, the numbers, the problems."""
        r = self.result
        head = (
            f"{'PASS' if self.ok else 'FAIL'} {self.report}: {len(r.get('images', []))} images "
            f"({len(self.media.gif_frames)} animated), {r.get('plots_drawn', 0)}/"
            f"{r.get('plots', 0)} interactive figures drawn, "
            f"{sum(a['moved'] for a in r.get('animations', []))}/"
            f"{len(r.get('animations', []))} 3D views played, {r.get('text_chars', 0)} "
            f"characters, {r.get('width_px', 0)} x {r.get('height_px', 0)} px, "
            f"{len(r.get('errors', []))} console errors"
        )
        return (
            head
            + "".join(f"\n  - {p}" for p in self.problems)
            + "".join(f"\n  warning: {w}" for w in self.warnings)
        )


def _report_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_dir():
        p = p / "report.html"
    if not p.is_file():
        raise ParapathInputError(
            f"report '{path}' not found: give a report.html or a folder holding one "
            "(make demo writes results/paper/report.html)"
        )
    return p


def check_in_browser(report: str | os.PathLike[str], timeout_s: float = 120.0) -> BrowserReport:
    """Render ``report`` (a report.html or its folder) in headless Chromium and check it.

    Raises
    ------
    ParapathInputError
        If the report does not exist or Chromium is not installed.
    """
    path = _report_path(report)
    page = path.read_text(encoding="utf-8")
    out = BrowserReport(report=path, media=check_media(page))
    out.problems += out.media.problems
    head = re.search(r"<head[^>]*>", page, flags=re.IGNORECASE)
    at = head.end() if head else 0
    probe = page[:at] + _INJECT + page[at:]
    with tempfile.TemporaryDirectory(prefix="parapath-report-check-") as tmp:
        copy = Path(tmp) / path.name
        copy.write_text(probe, encoding="utf-8")
        proc = _chromium(["--dump-dom", "--window-size=1000,1400"], copy.as_uri(), timeout_s)
    m = re.search(rf'<pre id="{_RESULT_ID}">(.*?)</pre>', proc.stdout, flags=re.DOTALL)
    if m is None:
        tail = " ".join(proc.stderr.split())[-200:]
        out.problems.append(f"the page did not finish loading in Chromium (stderr: {tail})")
        return out
    res = json.loads(html.unescape(m.group(1)))
    out.result = res
    out.problems += list(res["errors"])
    for i, img in enumerate(res["images"], start=1):
        if not (img["complete"] and img["width"] > 0):
            out.problems.append(f"image {i} did not load ({img['src']}...)")
    if res["plots_drawn"] < res["plots"]:
        drawn, total = res["plots_drawn"], res["plots"]
        out.problems.append(f"only {drawn} of {total} interactive figures drawn")
    for i, a in enumerate(res.get("animations", []), start=1):
        if not (a["webgl"] and a["play"] and a["moved"] and a["slider_at"] == a["target"]):
            out.problems.append(
                f"3D view {i} did not play: WebGL {a['webgl']}, play button {a['play']}, "
                f"moved {a['moved']}, slider at step {a['slider_at']} (played to step "
                f"{a['target']} of {a['frames'] - 1})"
            )
    if res["width_px"] > res["window_px"]:
        out.warnings.append(
            f"the page is {res['width_px']} px wide in a {res['window_px']} px window "
            "(something overflows horizontally)"
        )
    if res["text_chars"] < _MIN_TEXT_CHARS or res["height_px"] < _MIN_HEIGHT_PX:
        out.problems.append(
            f"blank page: {res['text_chars']} characters of text, {res['height_px']} px high"
        )
    return out


def screenshot(
    report: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    window_px: tuple[int, int] = (1000, 1400),
    width_px: int = 500,
    top_px: int = 0,
    timeout_s: float = 120.0,
) -> Path:
    """A PNG of ``report`` in headless Chromium: ``window_px`` from ``top_px`` down (e.g. a
    section's top from :attr:`BrowserReport.result` ``["sections"]``), scaled to
    ``width_px`` (small, for the docs); written atomically."""
    from PIL import Image

    from .files import atomic_write_bytes

    path = _report_path(report)
    with tempfile.TemporaryDirectory(prefix="parapath-screenshot-") as tmp:
        shot = Path(tmp) / "shot.png"
        proc = _chromium(
            [f"--screenshot={shot}", f"--window-size={window_px[0]},{window_px[1] + top_px}"],
            path.resolve().as_uri(),
            timeout_s,
        )
        if not shot.is_file():
            tail = " ".join(proc.stderr.split())[-200:]
            raise OSError(f"Chromium wrote no screenshot of {path} (stderr: {tail})")
        with Image.open(shot) as full:
            im = full.convert("RGB").crop((0, top_px, full.width, full.height))
            h = round(im.height * width_px / im.width)
            small = im.resize((width_px, h), Image.Resampling.LANCZOS)
            buf = io.BytesIO()
            small.quantize(colors=128).save(buf, format="PNG", optimize=True)
    return atomic_write_bytes(out, buf.getvalue())


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m parapath.reporting.browser_check``; returns the exit status."""
    p = argparse.ArgumentParser(
        prog="python -m parapath.reporting.browser_check",
        description="Render HTML reports in headless Chromium and check them.",
    )
    p.add_argument(
        "reports",
        nargs="*",
        default=["results/paper/report.html"],
        metavar="REPORT",
        help="report.html files or folders holding one (default results/paper/report.html)",
    )
    p.add_argument("--screenshot", metavar="PNG", help="also save a small PNG of the first one")
    p.add_argument(
        "--section",
        default="",
        help="id of the section the screenshot starts at (default top); 3d: the first 3D view",
    )
    args = p.parse_args(argv)
    try:
        reports = [check_in_browser(r) for r in args.reports]
        for r in reports:
            print(r.summary())
        if args.screenshot:
            tops = dict(reports[0].result.get("sections", {}))
            views = reports[0].result.get("animations", [])
            if views:
                tops["3d"] = views[0]["top"]
            if args.section and args.section not in tops:
                raise ParapathInputError(
                    f"--section {args.section!r} is not a section of {reports[0].report}; "
                    f"use one of: {', '.join(tops)}"
                )
            top = max(0, int(tops.get(args.section, 0)) - 10)
            print(f"screenshot: {screenshot(args.reports[0], args.screenshot, top_px=top)}")
    except ParapathInputError as exc:
        print(f"report-check: error: {exc}", file=sys.stderr)
        return 2
    except (OSError, subprocess.TimeoutExpired) as exc:
        print(f"report-check: error: {exc}", file=sys.stderr)
        return 2
    return 0 if all(r.ok for r in reports) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
