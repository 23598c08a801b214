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
import math
import os
import sys
from pathlib import Path

from . import chains
from .. import dumps, plotstyle


class UsageError(ValueError):
    """A bad argument or input file: the message names it (exit status 2)."""


def main(argv=None) -> int:
    try:
        return _main(argv)
    except UsageError as e:
        print(f"intruder-figure-chains: {e}", file=sys.stderr)
        return 2


def _dump(path: str, option: str, kind: str, columns: list[str] | int) -> list:
    """The frames of the dump `path` given as `option`, checked to be of `kind` (ATOMS or
    ENTRIES) with `columns` (names, or a count)."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{option} {path}: no such file")
    if p.is_dir():
        raise UsageError(f"{option} {path}: is a folder, not a dump file")
    try:
        frames = dumps.read_frames(p)
    except ValueError as e:
        raise UsageError(f"{option} {e}") from None
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot be read ({e.strerror})") from None
    what = "dump custom (ITEM: ATOMS id x y z radius ...)" if kind == "ATOMS" else \
        "dump local of compute force/chains (ITEM: ENTRIES with its 5 columns)"
    for f in frames:
        ok = (f.kind == kind and (set(columns) <= set(f.data.columns) if isinstance(columns, list)
                                  else f.data.shape[1] == columns))
        if not ok:
            raise UsageError(f"{option} {path}: the frame of step {f.step} is not a {what}; "
                             f"it has ITEM: {f.kind} {' '.join(f.data.columns)}")
    return frames


def _writable_parent(path: Path, option: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{option} {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"{option} {path}: the folder {parent} is not writable")
    if path.is_dir() and option == "--out":
        raise UsageError(f"{option} {path}: is a folder; give a file name (FILE.png and FILE.pdf are written)")


def _folder(path: str, option: str) -> None:
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {path}: is a file, not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot be made a folder ({e.strerror})") from None
    if not os.access(p, os.W_OK):
        raise UsageError(f"{option} {path}: not writable")


def _positive(value, option: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} {value:g}: a finite number > 0 is expected")


def _main(argv=None) -> int:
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
    for value, option in ((a.dt, "--dt"), (a.force_max, "--force-max"), (a.slab, "--slab")):
        _positive(value, option)
    _writable_parent(Path(a.out), "--out")
    for folder, option in ((a.vtk_dir, "--vtk-dir"), (a.pvd, "--pvd")):
        if folder:
            _folder(folder, option)
    atom_frames = _dump(a.atoms, "--atoms", "ATOMS", ["id", "x", "y", "z", "radius"])
    chain_frames = _dump(a.chains, "--chains", "ENTRIES", len(chains.CHAIN_COLUMNS))
    if a.steps:
        try:
            steps = [int(x) for x in a.steps.split(",")]
        except ValueError:
            raise UsageError(f"--steps {a.steps}: comma-separated whole step numbers are expected "
                             "(e.g. 0,5000,10000)") from None
    else:
        steps = [f.step for f in chain_frames]
    common = sorted({f.step for f in atom_frames} & {f.step for f in chain_frames})
    if not steps:
        raise UsageError("--steps: no step given")
    missing = [x for x in steps if x not in common]
    if missing:
        raise UsageError(f"--steps: step {missing[0]} is not a frame of both dumps; their common steps: "
                         f"{', '.join(map(str, common[:10]))}{' ...' if len(common) > 10 else ''}"
                         if common else "the atom and chain dumps share no step (dumps of different runs?)")
    for step in sorted(set(steps) | (set(common) if a.pvd else set())):
        try:
            chains.segments(dumps.frame_at(chain_frames, step), dumps.frame_at(atom_frames, step))
        except ValueError as e:  # chain atoms missing from the atom dump
            raise UsageError(f"step {step}: {e} (--atoms and --chains of different runs?)") from None
    if not any((dumps.frame_at(atom_frames, steps[0]).data["id"] == a.intruder_id)):
        raise UsageError(f"--intruder-id {a.intruder_id}: no such atom in {a.atoms}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plotstyle.use_style()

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
    try:
        written = plotstyle.save(fig, a.out)
        print(f"wrote {', '.join(map(str, written))}")
        if a.pvd:
            print(f"wrote {chains.write_series(a.pvd, atom_frames, chain_frames, a.dt)}")
    except OSError as e:
        raise UsageError(f"cannot write {e.filename or a.out} ({e.strerror})") from None
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
