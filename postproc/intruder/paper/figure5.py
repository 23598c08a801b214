"""Fig. 5 of a drag with frames (drag.in -var dump_every N): the strong force chains in side
views at rest and moving. Its measures (where the chains lie relative to the intruder, how
strong they are) are :func:`intruder.measures.dump_measures`.
"""
from __future__ import annotations

from pathlib import Path

from .. import dumps


#: Fig. 5's times [s]: the paper's (0, 0.22, 0.26) and a tenth of them
PAPER_TIMES = (0.0, 0.22, 0.26)
TENTH_TIMES = (0.0, 0.022, 0.026)


def draw(
    axes,
    folder: Path,
    times=TENTH_TIMES,
    force_max: float = 1000.0,
    slab: float = 0.03,
    z_top: float | None = 0.3,
) -> list:
    """Fig. 5 of a drag folder with frames: one side view per time of `times` (0: the bed
    before the drag, atoms_rest.dump; else the frame nearest that time since the drag's
    start, or a note that the drag was over). Returns the line collections drawn."""
    from . import chains

    folder = Path(folder)
    from ..files import read_summary

    summary = read_summary(folder / "drag.txt")
    dt = float(summary["timestep_s"])
    atoms = dumps.read_frames(folder / "atoms.dump")
    links = {f.step: f for f in dumps.read_frames(folder / "chains.dump")}
    start = atoms[0].step
    drawn = []
    for ax, t in zip(axes, times):
        if t == 0 and (folder / "atoms_rest.dump").is_file():
            a = dumps.read_frames(folder / "atoms_rest.dump")[0]
            c = dumps.read_frames(folder / "chains_rest.dump")[0]
            label = "t = 0 (at rest)"
        else:
            framed = [f for f in atoms if f.step in links]
            best = min(framed, key=lambda f: abs((f.step - start) * dt - t))
            t_best = (best.step - start) * dt
            if t - t_best > 2 * dt * (framed[1].step - framed[0].step if len(framed) > 1 else 1):
                ax.text(
                    0.5,
                    0.5,
                    f"t = {t:g} s: the drag was over\nat {summary['drag_time_s']:.3g} s",
                    transform=ax.transAxes,
                    ha="center",
                    va="center",
                )
                ax.set_axis_off()
                continue
            a, c = best, links[best.step]
            label = f"t = {t_best:.3f} s"
        lines = chains.plot_side_view(ax, a, chains.segments(c, a), force_max=force_max, slab=slab)
        if z_top is not None:
            ax.set_ylim(0.0, z_top)
        ax.set_title(label, loc="right")
        drawn.append(lines)
    return drawn


def main(argv=None) -> int:
    """``python -m intruder.paper.figure5 DRAG_FOLDER --out FILE``: Fig. 5 of a drag with
    frames (drag.in -var dump_every N) at t = 0, 0.022 and 0.026 s, a tenth of the paper's
    times, and a line saying where the intruder was at the paper's 0.22 and 0.26 s."""
    import argparse

    from .. import plotstyle
    from ..files import read_summary

    p = argparse.ArgumentParser(
        description="Fig. 5: the strong chains of a drag at rest and moving"
    )
    p.add_argument("folder", type=Path, help="a drag folder with atoms.dump and chains.dump")
    p.add_argument(
        "--out", type=Path, required=True, help="figure file without extension (PNG and PDF)"
    )
    p.add_argument("--force-max", type=float, default=1000.0, help="top of the colour scale [N]")
    a = p.parse_args(argv)
    if not (a.folder / "atoms.dump").is_file() or not (a.folder / "chains.dump").is_file():
        p.error(f"{a.folder}: no atoms.dump and chains.dump (run drag.in with -var dump_every N)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plotstyle.use_style()
    summary = read_summary(a.folder / "drag.txt")
    fig, axes = plt.subplots(1, 3, figsize=(plotstyle.DOUBLE, 2.9), layout="constrained")
    lines = draw(axes, a.folder, TENTH_TIMES, force_max=a.force_max)
    if lines:
        fig.colorbar(lines[-1], ax=axes.tolist(), label="contact force |F| (N)", shrink=0.8)
    plotstyle.panel_letters(axes)
    end = summary["drag_time_s"]
    fig.suptitle(
        f"k = {summary['K_N_per_m'] / 1000:g} kN/m, v = {summary['V_m_per_s']:g} m/s: "
        f"the drag reached x = {summary['x_stop_m']:g} m after {end:.3g} s"
        + (" (before the paper's 0.22 and 0.26 s)" if end < 0.22 else ""),
        fontsize=plotstyle.FONT_PT,
    )
    for path in plotstyle.save(fig, a.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
