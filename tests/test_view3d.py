"""The 3D view of the reports (parapath.reporting.view3d) and their Markdown rendering.

The view is checked against the robot's own skeleton (the drawn points are the skeleton's
points, in mm, to the written precision of 0.01 mm), the drawn links keep their modelled
lengths, the report embeds plotly.js once, and in headless Chromium (when installed) the
view draws with WebGL and plays to its last frame.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from parapath.config import paper_problem
from parapath.core.errors import ParapathInputError
from parapath.reporting.animation import Motion
from parapath.reporting.browser_check import check_in_browser, check_media, find_chromium
from parapath.reporting.html import ReportSection, markdown_html, render_report
from parapath.reporting.view3d import DECIMALS_MM, skeleton_view
from parapath.studies.paper.pipeline import table2_markdown

# Written to DECIMALS_MM decimals: half a unit of the last place, plus float noise.
_TOL_MM = 0.5 * 10.0**-DECIMALS_MM + 1e-9


@pytest.fixture(scope="module")
def paper_motions():
    """The paper's guess (T0 = 2 s) and the same shape stretched to 3 s."""
    problem = paper_problem((0.8, 0.2))
    st = problem.states(problem.x_guess, 101)
    t, q = st["t"], st["q"].T
    return problem.robot, [Motion("guess", t, q), Motion("slow", 1.5 * t, q)]


def _spec(fig) -> dict:
    return json.loads(fig.spec)


def _array(trace: dict) -> np.ndarray:
    """(P, 3) mm from plotly x, y, z lists (null -> NaN)."""
    return np.array([trace["x"], trace["y"], trace["z"]], dtype=float).T


def test_view_frames_are_the_skeleton(paper_motions):
    robot, motions = paper_motions
    spec = _spec(skeleton_view(robot, motions, n_frames=7))
    frames = spec["frames"]
    assert len(frames) == 7
    times = np.linspace(0.0, 3.0, 7)  # the longest motion's travel time
    assert [f["name"] for f in frames] == [f"{t:.3f}" for t in times]
    names = [t["name"] for t in spec["data"]]
    k_platform = names.index("slow: platform")
    sk = robot.skeleton(motions[1].at(times))
    for f, frame in enumerate(frames):
        assert frame["traces"] == frames[0]["traces"]
        drawn = _array(frame["data"][frame["traces"].index(k_platform)])
        expected = np.stack([sk.points[p][f] for p in (*sk.platform, sk.platform[0])]) * 1e3
        np.testing.assert_allclose(drawn, expected, rtol=0, atol=_TOL_MM)
    # The guess (2 s) holds its end pose after its end: frames at 2.5 s and 3 s are equal.
    k_guess = frames[0]["traces"].index(names.index("guess: platform"))
    np.testing.assert_array_equal(
        _array(frames[5]["data"][k_guess]), _array(frames[6]["data"][k_guess])
    )
    # The fixed base is written once, not per frame; the slider has one step per frame.
    assert names.index("guess: base") not in frames[0]["traces"]
    assert len(spec["layout"]["sliders"][0]["steps"]) == 7


def test_view_links_keep_their_modelled_lengths(paper_motions):
    robot, motions = paper_motions
    spec = _spec(skeleton_view(robot, motions[:1], n_frames=5))
    names = [t["name"] for t in spec["data"]]
    k = names.index("guess: crank")
    crank = next(
        link for link in robot.skeleton(motions[0].q[:, :1]).links if link.group == "crank"
    )
    frame = spec["frames"][3]
    seg = _array(frame["data"][frame["traces"].index(k)])  # a, b, NaN, a, b, NaN, a, b
    a, b = seg[0::3], seg[1::3]
    lengths = np.linalg.norm(b - a, axis=1)
    assert lengths.shape == (3,)
    # Each end rounded to 0.01 mm: the length to within sqrt(3) * 0.005 mm per end.
    np.testing.assert_allclose(lengths, crank.length * 1e3, rtol=0, atol=2 * np.sqrt(3) * _TOL_MM)


def test_view_rejects_bad_input(paper_motions):
    robot, motions = paper_motions
    with pytest.raises(ParapathInputError, match="at least one motion"):
        skeleton_view(robot, [])
    for bad in (1, 401, 2.5, True):
        with pytest.raises(ParapathInputError, match="n_frames"):
            skeleton_view(robot, motions, n_frames=bad)  # type: ignore[arg-type]


def _page(robot, motions) -> str:
    section = ReportSection(
        heading="3D",
        paragraphs=("A paragraph long enough that the page is not blank. " * 8,),
        interactive=(skeleton_view(robot, motions, n_frames=9),),
    )
    return render_report(title="view", intro_markdownish="intro", sections=[section])


def test_report_with_the_view_embeds_plotly_once(paper_motions):
    page = _page(*paper_motions)
    rep = check_media(page)
    assert rep.ok and rep.plots == 1, rep.problems
    assert page.count("Plotly.newPlot") == 1
    assert len(re.findall(r"plotly\.js v\d", page)) == 1  # the bundle's banner, once
    spec = json.loads(re.findall(r'data-target="[^"]+">(.*?)</script>', page)[0])
    assert len(spec["frames"]) == 9  # the frames reach the page (the loader passes them)


@pytest.mark.skipif(find_chromium() is None, reason="Chromium is not installed (make test in CI)")
def test_view_draws_and_plays_in_chromium(paper_motions, tmp_path):
    (tmp_path / "report.html").write_text(_page(*paper_motions), encoding="utf-8")
    rep = check_in_browser(tmp_path)
    assert rep.ok, rep.summary()
    (anim,) = rep.result["animations"]
    assert anim["webgl"] and anim["moved"] and anim["slider_at"] == anim["target"] == 4


# ------------------------------------------------------------------------------ Markdown


def test_markdown_fragments_render_as_html():
    out = markdown_html(
        "- one `code` and **bold**,\n  continued\n- two <script>x</script>\n\n"
        "| a | b |\n|---|---|\n| 1 | 2 |"
    )
    assert out.startswith("<ul>") and out.count("<li>") == 2
    assert "<code>code</code>" in out and "<strong>bold</strong>" in out
    assert "<script>" not in out and "&lt;script&gt;" in out  # raw HTML is escaped
    assert "<table>" in out and "<td>2</td>" in out
    assert "- one" not in out  # no list dash left as text


def test_paper_table2_notes_are_a_list_not_source():
    notes = table2_markdown([]).split("## What can and cannot be compared")[-1]
    section = ReportSection(heading="Table 2", notes=(notes,))
    page = render_report(title="t", intro_markdownish="", sections=[section])
    body = page.split("<body>")[1]
    assert "<pre>" not in body
    assert body.count("<li>") == 4
    assert "<code>mean_absolute_power</code>" in body and "`" not in body
