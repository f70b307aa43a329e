"""Tests for parapath.reporting.figures and parapath.reporting.html."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from parapath.reporting import files as report_files
from parapath.reporting.figures import (
    QUANTITY_LABELS,
    convergence_figure,
    pareto_figure,
    platform_path_figure,
    save_figure,
    time_series_figure,
)
from parapath.reporting.files import atomic_write_bytes, atomic_write_text
from parapath.reporting.html import FigureRef, ReportSection, Table, render_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _labels(fig: Figure) -> list[str]:
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel()]
        if hasattr(ax, "get_zlabel"):
            out.append(ax.get_zlabel())
    return out


def _series(n: int, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, t_end, n)
    y = np.stack([np.sin(t + k) for k in range(3)], axis=1)
    return t, y


def _path(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return np.stack([0.05 * s, 0.02 * np.sin(np.pi * s), 0.2 + 0.01 * s], axis=1)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def test_platform_path_figure_labels_and_mm_conversion() -> None:
    guess, opt = _path(20), _path(30)
    fig = platform_path_figure(guess, opt, title="Fig. 5")
    assert isinstance(fig, Figure)
    assert _labels(fig) == ["x [mm]", "y [mm]", "z [mm]"]
    ax = fig.axes[0]
    assert ax.get_title() == "Fig. 5"
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert lines["guess"].get_linestyle() == "--"
    assert lines["optimum"].get_linestyle() == "-"
    xs, _ys, _zs = lines["optimum"].get_data_3d()
    np.testing.assert_allclose(xs, opt[:, 0] * 1000.0)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"guess", "optimum", "start", "end"} <= set(legend)


def test_platform_path_figure_rejects_bad_shape() -> None:
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        platform_path_figure(np.zeros((5, 2)), _path(5), title="bad")


@pytest.mark.parametrize("quantity", list(QUANTITY_LABELS))
def test_time_series_figure_units_and_legend(quantity: str) -> None:
    tg, yg = _series(40, 1.0)
    to, yo = _series(50, 0.8)
    fig = time_series_figure(tg, yg, to, yo, quantity=quantity, title=f"crank {quantity}")
    ax = fig.axes[0]
    unit = {
        "angle": "[deg]",
        "velocity": "[deg/s]",
        "acceleration": "[deg/s^2]",
        "jerk": "[deg/s^3]",
        "torque": "[N m]",
    }[quantity]
    assert ax.get_xlabel() == "time [s]"
    assert ax.get_ylabel().endswith(unit)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    expected = [f"crank {k} {kind}" for k in (1, 2, 3) for kind in ("guess", "optimum")]
    assert legend == expected
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert lines["crank 1 guess"].get_linestyle() == "--"
    assert lines["crank 1 optimum"].get_linestyle() == "-"
    assert lines["crank 2 guess"].get_color() == lines["crank 2 optimum"].get_color()
    assert lines["crank 1 optimum"].get_color() != lines["crank 2 optimum"].get_color()
    factor = 1.0 if quantity == "torque" else 180.0 / np.pi
    np.testing.assert_allclose(lines["crank 3 optimum"].get_ydata(), yo[:, 2] * factor)
    np.testing.assert_allclose(lines["crank 3 optimum"].get_xdata(), to)


def test_time_series_figure_rejects_bad_input() -> None:
    t, y = _series(10, 1.0)
    with pytest.raises(ValueError, match="quantity"):
        time_series_figure(t, y, t, y, quantity="power", title="x")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="y_opt"):
        time_series_figure(t, y, t, y[:-1], quantity="angle", title="x")


def test_pareto_figure_labels_and_markers() -> None:
    time = np.array([2.0, 1.0, 3.0, 1.5])
    energy = 1.0 / time
    fig = pareto_figure(
        energy,
        time,
        energy_label="E, mean absolute power [W]",
        weighted=[(0.6, 1.7, "w = 0.5"), (0.9, 1.1, "w = 0.9")],
        guess=(1.2, 2.5),
    )
    ax = fig.axes[0]
    assert ax.get_xlabel() == "travel time T [s]"
    assert ax.get_ylabel() == "E, mean absolute power [W]"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["Pareto front", "w = 0.5", "w = 0.9", "guess"]
    front = ax.get_lines()[0]
    np.testing.assert_allclose(front.get_xdata(), np.sort(time))
    with pytest.raises(ValueError, match="same shape"):
        pareto_figure(energy, time[:-1], energy_label="E [J]")


def test_convergence_figure_labels() -> None:
    histories = {
        "GAOT": (np.array([10, 20, 30]), np.array([5.0, 3.0, 2.5])),
        "NSGA-II": (np.array([10, 20, 30, 40]), np.array([6.0, 4.0, 2.0, 1.9])),
    }
    fig = convergence_figure(histories, title="convergence", log_y=True)
    ax = fig.axes[0]
    assert "evaluations" in ax.get_xlabel()
    assert "best" in ax.get_ylabel() and "f" in ax.get_ylabel()
    assert ax.get_yscale() == "log"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["GAOT", "NSGA-II"]
    with pytest.raises(ValueError):
        convergence_figure({}, title="empty")


def test_save_figure_writes_png_atomically(tmp_path: Path) -> None:
    t, y = _series(20, 1.0)
    fig = time_series_figure(t, y, t, y, quantity="angle", title="angles")
    out = save_figure(fig, tmp_path / "sub" / "angles.png", dpi=50)
    assert out == tmp_path / "sub" / "angles.png"
    data = out.read_bytes()
    assert len(data) > 100
    assert data.startswith(PNG_SIGNATURE)
    assert [p.name for p in out.parent.iterdir()] == ["angles.png"]
    # 3D figure renders too
    out3 = save_figure(platform_path_figure(_path(5), _path(6), title="p"), tmp_path / "p.png")
    assert out3.read_bytes().startswith(PNG_SIGNATURE)


def test_figures_module_does_not_import_pyplot(tmp_path: Path) -> None:
    code = (
        "import sys, numpy as np\n"
        "import parapath.reporting.figures as f\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "p = np.zeros((4, 3)); t = np.linspace(0, 1, 4)\n"
        "f.save_figure(f.platform_path_figure(p, p, title='a'), sys.argv[1] + '/a.png', dpi=30)\n"
        "f.save_figure(f.time_series_figure(t, p, t, p, quantity='torque', title='b'),\n"
        "              sys.argv[1] + '/b.png', dpi=30)\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported while plotting'\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr


# --------------------------------------------------------------------------------------------
# Atomic writes
# --------------------------------------------------------------------------------------------


def test_atomic_write_bytes_and_text(tmp_path: Path) -> None:
    target = tmp_path / "out.bin"
    assert atomic_write_bytes(target, b"abc") == target
    assert target.read_bytes() == b"abc"
    atomic_write_bytes(target, b"defg")
    assert target.read_bytes() == b"defg"
    text_target = atomic_write_text(tmp_path / "a.txt", "héllo\n")
    assert text_target.read_text(encoding="utf-8") == "héllo\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "out.bin"]


def test_atomic_write_bad_data_leaves_original(tmp_path: Path) -> None:
    target = tmp_path / "keep.txt"
    target.write_bytes(b"original")
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "not bytes")  # type: ignore[arg-type]
    assert target.read_bytes() == b"original"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    # no partial file when the target did not exist
    with pytest.raises(TypeError):
        atomic_write_bytes(tmp_path / "new.txt", object())  # type: ignore[arg-type]
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_atomic_write_replace_failure_leaves_original(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "keep.png"
    target.write_bytes(b"original")

    def boom(src: object, dst: object) -> None:
        raise OSError("simulated replace failure")

    monkeypatch.setattr(report_files.os, "replace", boom)
    with pytest.raises(OSError, match="simulated"):
        atomic_write_bytes(target, b"new content")
    assert target.read_bytes() == b"original"
    with pytest.raises(OSError, match="simulated"):
        atomic_write_text(tmp_path / "fresh.html", "<p>x</p>")
    t, y = _series(5, 1.0)
    with pytest.raises(OSError, match="simulated"):
        save_figure(time_series_figure(t, y, t, y, quantity="jerk", title="j"), target, dpi=30)
    assert target.read_bytes() == b"original"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.png"]


# --------------------------------------------------------------------------------------------
# HTML report
# --------------------------------------------------------------------------------------------


def _write_png(path: Path) -> Path:
    t, y = _series(5, 1.0)
    return save_figure(time_series_figure(t, y, t, y, quantity="angle", title="x"), path, dpi=30)


def test_render_report_embeds_escapes_and_references(tmp_path: Path) -> None:
    fig_a = _write_png(tmp_path / "fig_angles.png")
    fig_b = _write_png(tmp_path / "fig_path.png")
    sections = [
        ReportSection(
            heading="Results <b>& more</b>",
            paragraphs=("E < 5 W & T > 1 s",),
            tables=(
                Table(
                    columns=("run", "E [W]"),
                    rows=(("<script>", "1.5"), ("opt", 2)),  # type: ignore[arg-type]
                    caption="summary",
                ),
                Table.from_rows([["a", "b"], ["1", "2"]]),
            ),
            figures=(
                FigureRef(fig_a, caption="crank angles", alt="angles <alt>"),
                FigureRef(fig_b, caption="platform path"),
            ),
            code=('parapath run --config "a&b.toml"', '{"key": "<v>"}'),
        ),
        ReportSection(heading="Second"),
    ]
    page = render_report(
        title="Report <1>",
        intro_markdownish="Intro with `code` and **bold** & <tag>.\n\n- item <1>\n- item 2",
        sections=sections,
    )
    assert page.startswith("<!DOCTYPE html>")
    assert "<title>Report &lt;1&gt;</title>" in page
    # escaping
    assert "<script>" not in page and "&lt;script&gt;" in page
    assert "E &lt; 5 W &amp; T &gt; 1 s" in page
    assert "Results &lt;b&gt;&amp; more&lt;/b&gt;" in page
    assert "&lt;tag&gt;" in page and "<code>code</code>" in page
    assert "<strong>bold</strong>" in page and "<li>item &lt;1&gt;</li>" in page
    assert "a&amp;b.toml" in page and "&quot;&lt;v&gt;&quot;" in page
    assert 'alt="angles &lt;alt&gt;"' in page
    # figure file names referenced
    for name in ("fig_angles.png", "fig_path.png"):
        assert f'data-file="{name}"' in page
    # images embedded as data URIs that decode to the PNG files
    uris = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(uris) == 2
    decoded = [base64.b64decode(u, validate=True) for u in uris]
    assert all(d.startswith(PNG_SIGNATURE) for d in decoded)
    assert decoded[0] == fig_a.read_bytes()
    # self-contained: no external resources
    assert 'src="http' not in page and "<link" not in page
    # rendering survives deleting the files afterwards (already embedded)
    out = atomic_write_text(tmp_path / "report.html", page)
    fig_a.unlink()
    assert "fig_angles.png" in out.read_text(encoding="utf-8")


def test_render_report_caption_equal_to_file_name(tmp_path: Path) -> None:
    fig = _write_png(tmp_path / "fig5.png")
    page = render_report(
        title="t",
        intro_markdownish="",
        sections=[ReportSection("h", figures=(FigureRef(fig, caption="fig5.png"),))],
    )
    assert 'data-file="fig5.png"' in page
    caption = re.search(r"<figcaption>(.*?)</figcaption>", page)
    assert caption is not None and caption.group(1).count("fig5.png") == 1  # not duplicated


def test_report_model_validation(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="cells"):
        Table(columns=("a", "b"), rows=(("1",),))
    section = ReportSection(heading="h", paragraphs="single paragraph")  # type: ignore[arg-type]
    assert section.paragraphs == ("single paragraph",)
    with pytest.raises(FileNotFoundError, match=r"missing\.png"):
        render_report(
            title="t",
            intro_markdownish="",
            sections=[ReportSection("h", figures=(FigureRef(tmp_path / "missing.png", "c"),))],
        )
    not_image = tmp_path / "x.png"
    not_image.write_text("hello")
    with pytest.raises(ValueError, match="not a PNG"):
        render_report(
            title="t",
            intro_markdownish="",
            sections=[ReportSection("h", figures=(FigureRef(not_image, "c"),))],
        )
