"""Draw the strong force chains of a drag (Fig. 5 of the paper) and write VTK.

    intruder-figure-chains --atoms DRAG/atoms.dump --chains DRAG/chains.dump [--out fig] [--pvd DIR] \
        [--steps 0,5000,10000] [--vtk-dir DIR] [--dt DT] [--force-max 1000] [--slab 0.03]

--out: one panel per step, written as PNG (300 dpi) and PDF, each labelled with its time since
the drag started (as series.csv's time_s); the atom and chain dumps must hold frames of the
same steps (drag.in -var dump_every N writes both, docs/visualise.md). --pvd writes every
common frame as binary (zlib) XML VTK, grains and chains, with DIR/drag.pvd, the index
ParaView opens as a time series. The timestep is read from the drag's drag.txt (or its
log.liggghts) beside the atom dump; --dt overrides it.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from . import chains
from .. import add_version_option, dumps, plotstyle


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="intruder-figure-chains", description=__doc__.splitlines()[0],
                                epilog="Example: docs/visualise.md.")
    p.add_argument("--atoms", required=True, type=Path,
                   help="the drag's atoms.dump (dump custom with at least id x y z radius)")
    p.add_argument("--chains", required=True, type=Path,
                   help="the drag's chains.dump (dump local of compute force/chains)")
    p.add_argument("--out", help="figure file name without extension: OUT.png (300 dpi) and OUT.pdf "
                   "are written, one panel per step of --steps (at least one of --out and --pvd)")
    p.add_argument("--steps", help="comma-separated steps to draw (default: every frame of the chain dump)")
    p.add_argument("--pvd", type=Path, help="also write every frame as binary XML VTK with a drag.pvd "
                   "index (a ParaView time series) into this folder")
    p.add_argument("--vtk-dir", type=Path,
                   help="also write chains_<step>.vtp (binary XML VTK) of the drawn steps into this folder")
    p.add_argument("--grain-fields", help="comma-separated point data of the grains in the VTK "
                   "series (default: all of the dump's: id,type,radius_m,velocity_m_s,force_N,"
                   "angular_velocity_rad_s; fewer make smaller files, docs/visualise.md)")
    p.add_argument("--dt", type=float, help="the drag's timestep [s] (default: timestep_s of drag.txt "
                   "beside --atoms, else the dt line of its log.liggghts)")
    p.add_argument("--force-max", type=float, default=1000.0,
                   help="top of the colour scale of |F| [N] (default 1000)")
    p.add_argument("--slab", type=float, default=None,
                   help="draw only the grains within this |y - y_intruder| [m] (default: all)")
    p.add_argument("--intruder-id", type=int, default=1, help="atom id of the intruder (default 1)")
    add_version_option(p)
    a = p.parse_args(argv)
    for name in ("atoms", "chains"):
        if not getattr(a, name).is_file():
            p.error(f"--{name} {getattr(a, name)}: no such file")
    if not (a.out or a.pvd):
        p.error("nothing to write: give --out (a figure), --pvd (a ParaView series) or both")
    try:
        dt = a.dt if a.dt is not None else chains.drag_timestep(a.atoms.parent)
    except ValueError as e:
        p.error(f"--atoms {a.atoms}: {e}")
    if not dt > 0:
        p.error(f"--dt {dt}: must be > 0")

    atom_frames = dumps.read_frames(a.atoms)
    chain_frames = dumps.read_frames(a.chains)
    grain_fields = [s.strip() for s in a.grain_fields.split(",")] if a.grain_fields else None
    unknown = set(grain_fields or []) - set(chains.grain_field_names(atom_frames[0]))
    if unknown:
        p.error(f"--grain-fields: no {', '.join(sorted(unknown))} in {a.atoms}; it has "
                f"{', '.join(chains.grain_field_names(atom_frames[0]))}")
    if a.out:
        draw(p, a, atom_frames, chain_frames, dt)
    if a.pvd:
        print(f"wrote {chains.write_series(a.pvd, atom_frames, chain_frames, dt, grain_fields)} "
              f"({len(chain_frames)} frames, dt = {dt:g} s)")
    return 0


def draw(p, a, atom_frames, chain_frames, dt) -> None:
    """The figure: one panel per step of --steps, each labelled with its time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plotstyle.use_style()
    start = min(f.step for f in atom_frames)  # the drag's first step (drag.in: dump_modify first yes)
    try:
        steps = [int(s) for s in a.steps.split(",")] if a.steps else [f.step for f in chain_frames]
    except ValueError:
        p.error(f"--steps {a.steps}: expected comma-separated whole numbers")
    first = atom_frames[0]
    height = float((first.data["z"] + first.data["radius"]).max()) - first.box[2, 0]
    wide = (first.box[0, 1] - first.box[0, 0]) > 1.5 * height  # the bed, not the empty box above
    # a long bed: one panel under the other; a short one: side by side
    shape = (len(steps), 1) if wide else (1, len(steps))
    figsize = (plotstyle.DOUBLE, 2.4 * len(steps)) if wide else (plotstyle.DOUBLE, 3.2)
    fig, axes = plt.subplots(*shape, figsize=figsize, squeeze=False, layout="constrained")
    axes = axes.ravel()
    lines = None
    for ax, step in zip(axes, steps):
        try:
            atoms = dumps.frame_at(atom_frames, step)
            segs = chains.segments(dumps.frame_at(chain_frames, step), atoms)
        except ValueError as e:
            p.error(f"--steps: {e}")
        lines = chains.plot_side_view(ax, atoms, segs, a.intruder_id, a.force_max, slab=a.slab)
        ax.set_title(f"{segs['chain'].nunique()} chains, {len(segs)} contacts", loc="right")
        ax.set_xlabel(f"x (m); t = {(step - start) * dt * 1e3:.1f} ms")  # since the drag's start
        if a.vtk_dir:
            a.vtk_dir.mkdir(parents=True, exist_ok=True)
            chains.write_vtp_chains(a.vtk_dir / f"chains_{step}.vtp", segs)
    fig.colorbar(lines, ax=axes.tolist(), label="contact force |F| (N)", shrink=0.6)
    if len(steps) > 1:
        plotstyle.panel_letters(axes)
    written = plotstyle.save(fig, a.out)
    print(f"wrote {', '.join(map(str, written))}")


if __name__ == "__main__":
    raise SystemExit(main())
