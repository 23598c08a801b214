"""intruder.plotstyle on the paper's figures: every figure a 300 dpi PNG and a PDF, no text
below 8 pt at the printed size, panel letters, plain-number log ticks, forces in N."""
import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from intruder import plotstyle  # noqa: E402
from intruder.paper import figures  # noqa: E402


@pytest.fixture
def agg():
    rows = []
    for k, v in itertools.product([100, 1000, 100000], [0.25, 1, 4, 32]):
        rows.append(
            {
                "K": k,
                "V": v,
                "mean_froude": 0.5 * v,
                "mean_solid_fraction": 0.6 - 0.001 * v,
                "max_tension_N": 3 * v + k / 1e4,
                "max_intruder_force_N": 2 * v + 1,
                "w_bulk_J": 0.01 * v,
                "w_bulk_fraction": 0.8,
                "n": 1,
            }
        )
    return pd.DataFrame(rows)


def texts(fig):
    fig.canvas.draw()
    return [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]


@pytest.mark.parametrize("draw", [figures.fig7, figures.fig8, figures.fig9])
def test_summary_figures_follow_the_style(tmp_path, agg, draw):
    plotstyle.use_style()
    fig, axes = plt.subplots(1, 2, figsize=plotstyle.size("double", 0.4), layout="constrained")
    draw(axes, agg)
    plotstyle.panel_letters(axes)
    sizes = [t.get_fontsize() for t in texts(fig)]
    assert min(sizes) >= plotstyle.FONT_PT
    assert [ax.get_title(loc="left") for ax in axes] == ["(a)", "(b)"]
    # the drag-rate axis: base-2 log, labelled 0.25 ... 32 in plain numbers
    lo, hi = axes[0].get_xlim()
    labels = [
        t.get_text()
        for t in axes[0].get_xticklabels()
        if t.get_text() and lo <= t.get_position()[0] <= hi
    ]
    assert labels == ["0.25", "0.5", "1", "2", "4", "8", "16", "32"]
    assert not any("^" in s or "e" in s for s in labels)
    png, pdf = plotstyle.save(fig, tmp_path / "fig")
    plt.close(fig)
    from PIL import Image

    with Image.open(png) as im:
        assert round(im.info["dpi"][0]) == plotstyle.DPI
        width_in = im.size[0] / im.info["dpi"][0]
    assert width_in <= plotstyle.DOUBLE + 0.1  # made at the printed width: 8 pt stays 8 pt
    assert pdf.read_bytes().startswith(b"%PDF")


def test_forces_are_in_newtons(agg):
    plotstyle.use_style()
    fig, axes = plt.subplots(3, 1)
    t = np.linspace(0, 1, 50)
    series = pd.DataFrame(
        {
            "time_s": t,
            "tension_N": 5 * t,
            "intruder_x_m": t,
            "f_intr_x_N": -5 * t,
            "f_sf_N": 4 * t,
            "chains_short": 1,
            "chains_long": 0,
        }
    )
    figures.fig6_case(axes, series)
    figures.fig6_legend(fig, np.array(axes)[:, None])
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [
        "T",
        "$-F_{intr,x}$ (Eq. 4)",
        "$F_{SF}$ (Eq. 5)",
        "short chains (3-5 grains)",
        "long chains (6+ grains)",
    ]
    assert axes[0].get_ylabel() == "T (N)" and axes[1].get_ylabel() == "force (N)"
    np.testing.assert_allclose(axes[0].get_lines()[0].get_ydata(), 5 * t)  # not divided by 1000
    assert min(t.get_fontsize() for t in texts(fig)) >= plotstyle.FONT_PT
    plt.close(fig)


def test_short_log_axis_labels_minor_ticks():
    plotstyle.use_style()
    fig, ax = plt.subplots()
    ax.plot([1, 2], [4, 40])
    plotstyle.log_axis(ax, "y")
    ax.set_ylim(4, 40)
    fig.canvas.draw()
    shown = [t.get_text() for t in ax.get_yticklabels(minor=True) if t.get_text()]
    shown += [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert {"5", "10", "20", "30"} <= set(shown)  # more than the one decade label
    plt.close(fig)


def test_fig3_draws_tension_in_newtons_and_the_free_surface_above_the_intruder():
    """fig3_trace as intruder-report draws it: (a) T in N, not kN; (b) the intruder's centre and
    the free surface at intruder z + depth below the surface."""
    plotstyle.use_style()
    fig, axes = plt.subplots(
        2, 1, figsize=plotstyle.size("single", 1.05), sharex=True, layout="constrained"
    )
    t = np.linspace(0, 0.8, 50)
    z = 0.09 + 0.1 * t
    series = pd.DataFrame(
        {"time_s": t, "tension_N": 100 * t, "intruder_z_m": z, "depth_m": 0.24 - z}
    )
    figures.fig3_trace(axes, series)
    plotstyle.panel_letters(axes)
    assert axes[0].get_ylabel() == "tension T (N)"
    np.testing.assert_allclose(axes[0].get_lines()[0].get_ydata(), 100 * t)
    by_label = {ln.get_label(): ln.get_ydata() for ln in axes[1].get_lines()}
    np.testing.assert_allclose(by_label["free surface above it"], 0.24)
    np.testing.assert_allclose(by_label["intruder centre"], z)
    assert [ax.get_title(loc="left") for ax in axes] == ["(a)", "(b)"]
    assert min(t.get_fontsize() for t in texts(fig)) >= plotstyle.FONT_PT
    plt.close(fig)


def test_a_figure_redrawn_from_the_same_data_is_the_same_file(tmp_path, agg):
    """No creation date in the PDF (nor in the PNG): redrawing a report from an unchanged
    archive leaves its committed figures byte for byte as they were."""

    def draw(where):
        plotstyle.use_style()
        fig, axes = plt.subplots(1, 2, figsize=plotstyle.size("double", 0.4))
        figures.fig8(axes, agg)
        where.mkdir()
        written = plotstyle.save(fig, where / "fig8")
        plt.close(fig)
        return written

    first, second = draw(tmp_path / "a"), draw(tmp_path / "b")
    for a, b in zip(first, second):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert b"CreationDate" not in first[1].read_bytes()
