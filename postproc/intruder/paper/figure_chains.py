"""Draw the strong force chains of a drag (Fig. 5 of the paper) and write VTK.

    /usr/bin/python3 -m intruder.paper.figure_chains --atoms atoms.dump --chains chains.dump \
        --out fig.png [--steps 0,5000,10000] [--vtk-dir DIR] [--force-max 1000] [--slab 0.03]

Run from postproc/ (or with postproc/ on PYTHONPATH). One panel per step;
the atom and chain dumps must hold frames of the same steps.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from . import chains
from .. import dumps


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--atoms", required=True, help="dump custom with columns id x y z radius")
    p.add_argument("--chains", required=True, help="dump local of compute force/chains")
    p.add_argument("--out", required=True, help="figure file (.png or .pdf)")
    p.add_argument("--steps", help="comma-separated steps (default: all frames of the chain dump)")
    p.add_argument("--vtk-dir", help="also write chains_<step>.vtk here")
    p.add_argument("--force-max", type=float, default=1000.0, help="top of the colour scale [N]")
    p.add_argument("--slab", type=float, default=None, help="show grains within this |dy| of the intruder [m]")
    p.add_argument("--intruder-id", type=int, default=1)
    a = p.parse_args(argv)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    atom_frames = dumps.read_frames(a.atoms)
    chain_frames = dumps.read_frames(a.chains)
    steps = [int(s) for s in a.steps.split(",")] if a.steps else [f.step for f in chain_frames]
    fig, axes = plt.subplots(len(steps), 1, figsize=(7, 2.9 * len(steps)), squeeze=False,
                             layout="constrained")
    lines = None
    for ax, step in zip(axes[:, 0], steps):
        atoms = dumps.frame_at(atom_frames, step)
        segs = chains.segments(dumps.frame_at(chain_frames, step), atoms)
        lines = chains.plot_side_view(ax, atoms, segs, a.intruder_id, a.force_max, slab=a.slab)
        ax.set_title(f"step {step}: {segs['chain'].nunique()} strong chains, {len(segs)} contacts",
                     fontsize=9)
        if a.vtk_dir:
            Path(a.vtk_dir).mkdir(parents=True, exist_ok=True)
            chains.write_vtk(Path(a.vtk_dir) / f"chains_{step}.vtk", segs)
    fig.colorbar(lines, ax=axes[:, 0].tolist(), label="contact force |F| (N)", shrink=0.6)
    fig.savefig(a.out, dpi=90)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
