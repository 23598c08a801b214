"""One plot style for every figure the package writes, fit to print.

    from intruder import plotstyle
    plotstyle.use_style()                      # before making figures
    fig, axes = plt.subplots(1, 2, figsize=plotstyle.size("double", 0.4))
    ...
    plotstyle.panel_letters(axes)              # (a), (b), ... at the top left of each panel
    plotstyle.save(fig, out / "fig7")          # fig7.png at 300 dpi and fig7.pdf (vector)

The rules: PNG at DPI (300) and a vector PDF of every figure; no text below FONT_PT
(8 pt) at the printed size (figures are made at their printed width: SINGLE or DOUBLE
column); panel letters; log axes labelled with plain numbers (0.25, 1, 4, 32 rather than
2^-2 or 10^0.6), minor ticks labelled only on short axes; perceptually uniform colour maps (viridis for
a scalar field, cividis sampled for ordered series such as the stiffnesses) instead of
jet; forces in N (the forces of these beds are 0.1-1000 N; kN would give 0.00x labels).
"""
from __future__ import annotations

from pathlib import Path

DPI = 300
FONT_PT = 8
SINGLE = 3.5  # in, one journal column (89 mm)
DOUBLE = 7.0  # in, two columns (178 mm)
CMAP = "viridis"  # scalar fields
# contact forces over light grey grains: viridis reversed and without its lightest
# (yellow) sixth, so that the strongest contacts are darkest and the weakest still stand
# out from the grains (force_cmap())
FORCE_CMAP = "viridis"
SERIES_CMAP = "cividis"

_RC = {
    "font.size": FONT_PT,
    "axes.titlesize": FONT_PT,
    "axes.labelsize": FONT_PT,
    "xtick.labelsize": FONT_PT,
    "ytick.labelsize": FONT_PT,
    "legend.fontsize": FONT_PT,
    "figure.titlesize": FONT_PT + 1,
    "legend.frameon": False,
    "axes.linewidth": 0.6,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "image.cmap": CMAP,
    "savefig.dpi": DPI,
    "figure.dpi": 100,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    "pdf.fonttype": 42,
    "ps.fonttype": 42,  # TrueType in the PDF: editable text
}


def use_style() -> None:
    """Set matplotlib's parameters to the package's style (call once, before plotting)."""
    import matplotlib

    matplotlib.rcParams.update(_RC)


def size(width: str = "double", aspect: float = 0.4) -> tuple[float, float]:
    """(width, height) in inches of a figure one ("single") or two ("double") columns
    wide with height = aspect x width."""
    w = {"single": SINGLE, "double": DOUBLE}[width]
    return (w, aspect * w)


def ordered_colours(n: int) -> list:
    """n colours of a perceptually uniform map in order (the lightest end left out, so
    every line stays visible on white)."""
    import matplotlib

    cmap = matplotlib.colormaps[SERIES_CMAP]
    return [cmap(0.85 * i / max(n - 1, 1)) for i in range(n)]


def force_cmap():
    """The colour map of contact forces: viridis from 0.85 (weak, green) to 0 (strong,
    dark purple); luminance still changes monotonically."""
    import matplotlib
    import numpy as np
    from matplotlib.colors import ListedColormap

    base = matplotlib.colormaps[FORCE_CMAP]
    return ListedColormap(base(np.linspace(0.85, 0.0, 256)), name="intruder_force")


def panel_letters(axes, start: str = "a") -> None:
    """Bold (a), (b), ... as the left-hand title of each panel, in reading order (the
    centre title stays free for the panel's own title)."""
    import numpy as np

    for i, ax in enumerate(np.ravel(axes)):
        ax.set_title(f"({chr(ord(start) + i)})", loc="left", fontweight="bold")


def log_axis(ax, which: str = "x", base: float = 10) -> None:
    """A log axis with plain-number labels: major ticks at the powers of `base` (2 for the
    drag rates 0.25 ... 32 m/s), labelled like 0.25 or 1000; minor ticks (base 10) are
    labelled too when the axis spans about a decade or less, so it never shows one label."""
    from matplotlib import ticker

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log", base=base)
    # every power of the base (base 2: 0.25, 0.5, ..., 32, all eight rates of Table 2)
    axis.set_major_locator(ticker.LogLocator(base=base, numticks=30))
    axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    if base == 10:
        axis.set_minor_locator(ticker.LogLocator(base=10, subs=tuple(range(2, 10))))
        axis.set_minor_formatter(_short_decade_formatter())
    else:
        axis.set_minor_formatter(ticker.NullFormatter())


def _short_decade_formatter():
    from matplotlib import ticker

    class ShortDecadeLabels(ticker.Formatter):
        """Minor-tick labels of a base-10 log axis: none on an axis of two decades or
        more; 2, 3, 5 (x a power of ten) on a shorter one; every one below 0.7 decade."""

        def __call__(self, x, pos=None):
            import math

            lo, hi = sorted(self.axis.get_view_interval())
            if lo <= 0 or x <= 0:
                return ""
            decades = math.log10(hi / lo)
            lead = round(x / 10 ** math.floor(math.log10(x) + 1e-9))
            if decades >= 2 or (decades >= 0.7 and lead not in (2, 3, 5)):
                return ""
            return f"{x:g}"

    return ShortDecadeLabels()


def save(fig, path: str | Path) -> list[Path]:
    """Write `fig` as PATH.png (DPI) and PATH.pdf; a suffix on `path` is replaced.
    Returns the two paths."""
    path = Path(path)
    stem = path.with_suffix("") if path.suffix in (".png", ".pdf") else path
    written = []
    for ext in ("png", "pdf"):
        target = stem.with_name(stem.name + "." + ext)
        # no creation date in the PDF: a figure redrawn from the same data is the same file
        fig.savefig(target, dpi=DPI, metadata={"CreationDate": None} if ext == "pdf" else None)
        written.append(target)
    return written
