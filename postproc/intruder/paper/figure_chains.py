"""Draw the strong force chains of a drag (Fig. 5 of the paper) and write VTK.

    intruder-figure-chains --atoms atoms.dump --chains chains.dump --out fig.png \
        [--steps 0,5000,10000] [--vtk-dir DIR] [--pvd DIR --dt DT] [--force-max 1000] [--slab 0.03]

One panel per step, written as PNG (300 dpi) and PDF; the atom and chain dumps must
hold frames of the same steps (drag.in -var dump_every N writes both, docs/visualise.md).
--pvd writes every common frame as XML VTK (grains and chains) with DIR/drag.pvd, the
index ParaView opens as a time series.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from . import chains
from .. import dumps, plotstyle


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--atoms", required=True, help="dump custom with columns id x y z radius")
    p.add_argument("--chains", required=True, help="dump local of compute force/chains")
    p.add_argument("--out", required=True, help="figure file: FILE.png and FILE.pdf are written")
    p.add_argument("--steps", help="comma-separated steps (default: all frames of the chain dump)")
    p.add_argument("--vtk-dir", help="also write chains_<step>.vtk (legacy VTK) of the drawn steps here")
    p.add_argument("--pvd", help="also write every frame as XML VTK with a drag.pvd index here")
    p.add_argument("--dt", type=float, help="timestep [s]: the .pvd's times are step x dt (default: steps)")
    p.add_argument("--force-max", type=float, default=1000.0, help="top of the colour scale [N]")
    p.add_argument("--slab", type=float, default=None, help="show grains within this |dy| of the intruder [m]")
    p.add_argument("--intruder-id", type=int, default=1)
    a = p.parse_args(argv)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plotstyle.use_style()

    atom_frames = dumps.read_frames(a.atoms)
    chain_frames = dumps.read_frames(a.chains)
    steps = [int(s) for s in a.steps.split(",")] if a.steps else [f.step for f in chain_frames]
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
        atoms = dumps.frame_at(atom_frames, step)
        segs = chains.segments(dumps.frame_at(chain_frames, step), atoms)
        lines = chains.plot_side_view(ax, atoms, segs, a.intruder_id, a.force_max, slab=a.slab)
        ax.set_title(f"{segs['chain'].nunique()} chains, {len(segs)} contacts", loc="right")
        ax.set_xlabel(f"x (m), step {step}")
        if a.vtk_dir:
            Path(a.vtk_dir).mkdir(parents=True, exist_ok=True)
            chains.write_vtk(Path(a.vtk_dir) / f"chains_{step}.vtk", segs)
    fig.colorbar(lines, ax=axes.tolist(), label="contact force |F| (N)", shrink=0.6)
    if len(steps) > 1:
        plotstyle.panel_letters(axes)
    written = plotstyle.save(fig, a.out)
    print(f"wrote {', '.join(map(str, written))}")
    if a.pvd:
        print(f"wrote {chains.write_series(a.pvd, atom_frames, chain_frames, a.dt)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
