"""The paper's figures from a study's measures (intruder.paper.analysis). Every function
takes a matplotlib Axes (or an array of them) and draws into it, in the package's plot
style (intruder.plotstyle: call plotstyle.use_style() first; forces in N, log axes with
plain labels, stiffnesses coloured in order along a perceptually uniform map)."""
from __future__ import annotations

import pandas as pd

from .. import plotstyle


MARKERS = ("o", "s", "^", "D", "v", "P")


def _per_k(ax, agg: pd.DataFrame, column: str, ylabel: str, logy: bool = False):
    """One line per stiffness k: the mean over packings with ± 1 sd error bars (none with one
    packing), each k its own colour and marker; the panel says how many packings. A
    stiffness with fewer than three rates is drawn as markers only (two points are no trend)."""
    if column not in agg:
        ax.text(0.5, 0.5, f"no {column} in this study", transform=ax.transAxes, ha="center")
        return
    ks = sorted(agg["K"].unique())
    n = agg[column + "_n"] if column + "_n" in agg else agg["n"]
    several = int(n.max()) > 1
    for colour, marker, k in zip(plotstyle.ordered_colours(len(ks)), MARKERS, ks):
        g = agg[agg["K"] == k].sort_values("V")
        sd = g.get(column + "_sd") if several else None
        ax.errorbar(
            g["V"],
            g[column],
            yerr=None if sd is None else sd.fillna(0),
            marker=marker,
            ls="-" if len(g) >= 3 else "none",
            capsize=2 if several else 0,
            color=colour,
            label=f"k = {k / 1000:g} kN/m",
        )
    plotstyle.log_axis(ax, "x", base=2)
    if logy:
        plotstyle.log_axis(ax, "y")
    ax.set_xlabel("drag rate $v_{drag}$ (m/s)")
    ax.set_ylabel(ylabel)
    lo, hi = int(n.min()), int(n.max())
    packings = f"{lo} packing{'s' if lo > 1 else ''}" if lo == hi else f"{lo}-{hi} packings"
    ax.set_title(
        f"mean ± sd, n = {packings}" if several else f"one packing (n = {lo})", loc="right"
    )
    # markers only in the legend: an error bar is no entry of its own
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(
        [h[0] if isinstance(h, tuple) else getattr(h, "lines", [h])[0] for h in handles], labels
    )


def fig3_trace(axes, series: pd.DataFrame, title: str = "DEM calibration"):
    """Fig. 3: (a) the tension in the spring against the time since the drag start; (b) the
    height of the intruder's centre and of the free surface above it (intruder z + depth_m),
    which shows whether the intruder rises through the bed. One Axes: (a) only."""
    import numpy as np

    axes = np.ravel(axes)
    a = axes[0]
    a.plot(series["time_s"], series["tension_N"], lw=0.8, color=plotstyle.ordered_colours(2)[0])
    a.set_ylabel("tension T (N)")
    a.set_title(title, loc="right")  # the left is the panel letter's
    if len(axes) < 2:
        a.set_xlabel("time since the drag start (s)")
        return
    b = axes[1]
    b.plot(
        series["time_s"],
        series["intruder_z_m"] + series["depth_m"],
        lw=0.8,
        color=plotstyle.ordered_colours(3)[1],
        label="free surface above it",
    )
    b.plot(series["time_s"], series["intruder_z_m"], lw=0.8, color="k", label="intruder centre")
    b.set_xlabel("time since the drag start (s)")
    b.set_ylabel("height z (m)")
    b.legend(loc="lower right")


def fig6_case(axes, series: pd.DataFrame):
    """Fig. 6, one column: (a) T and intruder x vs time, (b) T, F_intr and F_SF vs
    displacement, (c) short and long chains vs displacement. No legends: every column draws
    the same lines, so the figure carries one shared legend (:func:`fig6_legend`)."""
    a, b, c = axes
    a.plot(series["time_s"], series["tension_N"], lw=0.8, label="T")
    a.set_xlabel("time (s)")
    a.set_ylabel("T (N)")
    from matplotlib.ticker import MaxNLocator

    a.xaxis.set_major_locator(MaxNLocator(4))  # a 32 m/s drag lasts 0.01 s: few, short labels
    a2 = a.twinx()
    a2.plot(series["time_s"], series["intruder_x_m"], color="k", lw=0.8, ls="--")
    a2.set_ylabel("intruder x (m), dashed")
    d = series["intruder_x_m"] - series["intruder_x_m"].iloc[0]
    b.plot(d, series["tension_N"], lw=0.8, label="T")
    b.plot(d, -series["f_intr_x_N"], lw=0.8, label="$-F_{intr,x}$ (Eq. 4)")
    b.plot(d, series["f_sf_N"], lw=0.8, label="$F_{SF}$ (Eq. 5)")
    b.set_xlabel("displacement (m)")
    b.set_ylabel("force (N)")
    # colours of their own: row (b) takes the first five of the default cycle
    c.plot(d, series["chains_short"], lw=0.8, color="tab:brown", label="short chains (3-5 grains)")
    c.plot(d, series["chains_long"], lw=0.8, color="tab:cyan", label="long chains (6+ grains)")
    c.set_xlabel("displacement (m)")
    c.set_ylabel("strong chains")
    c.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts


def fig6_legend(fig, axes) -> None:
    """One legend for rows (b) and (c), in `fig` (a strip of its own under the panels)."""
    col = max(range(axes.shape[1]), key=lambda j: len(axes[1, j].get_lines()))
    handles, labels = [], []
    for ax in (axes[1, col], axes[2, col]):
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="center", ncol=4)


def fig7(axes, agg: pd.DataFrame):
    """Fig. 7: (a) mean Froude number, (b) mean solid fraction, against drag rate."""
    _per_k(axes[0], agg, "mean_froude", "mean Fr", logy=True)
    _per_k(axes[1], agg, "mean_solid_fraction", "mean solid fraction")


def fig8(axes, agg: pd.DataFrame):
    """Fig. 8: (a) maximum tension, (b) maximum force on the intruder."""
    _per_k(axes[0], agg, "max_tension_N", "max tension (N)", logy=True)
    _per_k(axes[1], agg, "max_intruder_force_N", "max $|F_{intr,x}|$ (N)", logy=True)


def fig9(axes, agg: pd.DataFrame):
    """Fig. 9: (a) work on the assembly, (b) normalised by the work on the system."""
    _per_k(axes[0], agg, "w_bulk_J", "$W_{bulk}$ (J)", logy=True)
    _per_k(axes[1], agg, "w_bulk_fraction", "$W_{bulk}/W_{spring}$ (energy reading of Eq. 7)")
    axes[1].set_ylim(0, 1.05)
