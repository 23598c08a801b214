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
import math
import os
from pathlib import Path

from . import chains
from .. import add_version_option, dumps, plotstyle


class UsageError(ValueError):
    """A bad argument or input file: the message names it (exit status 2, as argparse's)."""


def _dump(path: Path, option: str, kind: str, columns: list[str] | int) -> list:
    """The frames of the dump `path` given as `option`, checked to be of `kind` (ATOMS or
    ENTRIES) with `columns` (names, or a count)."""
    if not path.exists():
        raise UsageError(f"{option} {path}: no such file")
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a folder, not a dump file")
    try:
        frames = dumps.read_frames(path)
    except ValueError as e:
        raise UsageError(f"{option} {e}") from None
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot be read ({e.strerror})") from None
    what = (
        "dump custom (ITEM: ATOMS id x y z radius ...)"
        if kind == "ATOMS"
        else "dump local of compute force/chains (ITEM: ENTRIES with its 5 columns)"
    )
    for f in frames:
        ok = f.kind == kind and (
            set(columns) <= set(f.data.columns)
            if isinstance(columns, list)
            else f.data.shape[1] == columns
        )
        if not ok:
            raise UsageError(
                f"{option} {path}: the frame of step {f.step} is not a {what}; "
                f"it has ITEM: {f.kind} {' '.join(f.data.columns)}"
            )
    return frames


def _writable_parent(path: Path, option: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{option} {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"{option} {path}: the folder {parent} is not writable")
    if path.is_dir():
        raise UsageError(
            f"{option} {path}: is a folder; give a file name (FILE.png and FILE.pdf are written)"
        )


def _folder(path: Path, option: str) -> None:
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path}: is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot be made a folder ({e.strerror})") from None
    if not os.access(path, os.W_OK):
        raise UsageError(f"{option} {path}: not writable")


def _positive(value, option: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} {value:g}: a finite number > 0 is expected")


def _steps(a, atom_frames, chain_frames) -> list[int]:
    """The steps to draw (--steps, else every chain frame), each a frame of both dumps whose
    chains join grains of the atom dump."""
    if a.steps:
        try:
            steps = [int(x) for x in a.steps.split(",")]
        except ValueError:
            raise UsageError(
                f"--steps {a.steps}: comma-separated whole step numbers are expected "
                "(e.g. 0,5000,10000)"
            ) from None
    else:
        steps = [f.step for f in chain_frames]
    if not steps:
        raise UsageError("--steps: no step given")
    common = sorted({f.step for f in atom_frames} & {f.step for f in chain_frames})
    missing = [x for x in steps if x not in common]
    if missing:
        raise UsageError(
            f"--steps: step {missing[0]} is not a frame of both dumps; their common steps: "
            f"{', '.join(map(str, common[:10]))}{' ...' if len(common) > 10 else ''}"
            if common
            else "the atom and chain dumps share no step (dumps of different runs?)"
        )
    for step in sorted(set(steps) | (set(common) if a.pvd else set())):
        try:
            chains.segments(dumps.frame_at(chain_frames, step), dumps.frame_at(atom_frames, step))
        except ValueError as e:  # chain atoms missing from the atom dump
            raise UsageError(
                f"step {step}: {e} (--atoms and --chains of different runs?)"
            ) from None
    if not (dumps.frame_at(atom_frames, steps[0]).data["id"] == a.intruder_id).any():
        raise UsageError(f"--intruder-id {a.intruder_id}: no such atom in {a.atoms}")
    return steps


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="intruder-figure-chains",
        description=__doc__.splitlines()[0],
        epilog="Example: docs/visualise.md.",
    )
    p.add_argument(
        "--atoms",
        required=True,
        type=Path,
        help="the drag's atoms.dump (dump custom with at least id x y z radius)",
    )
    p.add_argument(
        "--chains",
        required=True,
        type=Path,
        help="the drag's chains.dump (dump local of compute force/chains)",
    )
    p.add_argument(
        "--out",
        help="figure file name without extension: OUT.png (300 dpi) and OUT.pdf "
        "are written, one panel per step of --steps (at least one of --out and --pvd)",
    )
    p.add_argument(
        "--steps", help="comma-separated steps to draw (default: every frame of the chain dump)"
    )
    p.add_argument(
        "--pvd",
        type=Path,
        help="also write every frame as binary XML VTK with a drag.pvd "
        "index (a ParaView time series) into this folder",
    )
    p.add_argument(
        "--vtk-dir",
        type=Path,
        help="also write chains_<step>.vtp (binary XML VTK) of the drawn steps into this folder",
    )
    p.add_argument(
        "--grain-fields",
        help="comma-separated point data of the grains in the VTK "
        "series (default: all of the dump's: id,type,radius_m,velocity_m_s,force_N,"
        "angular_velocity_rad_s; fewer make smaller files, docs/visualise.md)",
    )
    p.add_argument(
        "--dt",
        type=float,
        help="the drag's timestep [s] (default: timestep_s of drag.txt "
        "beside --atoms, else the dt line of its log.liggghts)",
    )
    p.add_argument(
        "--force-max",
        type=float,
        default=1000.0,
        help="top of the colour scale of |F| [N] (default 1000)",
    )
    p.add_argument(
        "--slab",
        type=float,
        default=None,
        help="draw only the grains within this |y - y_intruder| [m] (default: all)",
    )
    p.add_argument("--intruder-id", type=int, default=1, help="atom id of the intruder (default 1)")
    add_version_option(p)
    a = p.parse_args(argv)
    try:
        return _run(a)
    except UsageError as e:
        p.error(str(e))


def _run(a) -> int:
    for value, option in ((a.dt, "--dt"), (a.force_max, "--force-max"), (a.slab, "--slab")):
        _positive(value, option)
    if not (a.out or a.pvd):
        raise UsageError(
            "nothing to write: give --out (a figure), --pvd (a ParaView series) or both"
        )
    if a.out:
        _writable_parent(Path(a.out), "--out")
    for folder, option in ((a.vtk_dir, "--vtk-dir"), (a.pvd, "--pvd")):
        if folder:
            _folder(folder, option)
    atom_frames = _dump(a.atoms, "--atoms", "ATOMS", ["id", "x", "y", "z", "radius"])
    chain_frames = _dump(a.chains, "--chains", "ENTRIES", len(chains.CHAIN_COLUMNS))
    steps = _steps(
        a, atom_frames, chain_frames
    )  # what the dumps hold, before what lies beside them
    try:
        dt = a.dt if a.dt is not None else chains.drag_timestep(a.atoms.parent)
    except ValueError as e:
        raise UsageError(f"--atoms {a.atoms}: {e}") from None
    if not dt > 0:
        raise UsageError(f"--dt {dt}: must be > 0")
    grain_fields = [s.strip() for s in a.grain_fields.split(",")] if a.grain_fields else None
    unknown = set(grain_fields or []) - set(chains.grain_field_names(atom_frames[0]))
    if unknown:
        raise UsageError(
            f"--grain-fields: no {', '.join(sorted(unknown))} in {a.atoms}; it has "
            f"{', '.join(chains.grain_field_names(atom_frames[0]))}"
        )
    try:
        if a.out:
            draw(a, atom_frames, chain_frames, dt, steps)
        if a.pvd:
            print(
                f"wrote {chains.write_series(a.pvd, atom_frames, chain_frames, dt, grain_fields)} "
                f"({len(chain_frames)} frames, dt = {dt:g} s)"
            )
    except OSError as e:
        raise UsageError(f"cannot write {e.filename or a.out or a.pvd} ({e.strerror})") from None
    return 0


def draw(a, atom_frames, chain_frames, dt, steps: list[int]) -> None:
    """The figure: one panel per step of `steps`, each labelled with its time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plotstyle.use_style()
    start = min(
        f.step for f in atom_frames
    )  # the drag's first step (drag.in: dump_modify first yes)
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
        atoms = dumps.frame_at(atom_frames, step)  # checked by _steps
        segs = chains.segments(dumps.frame_at(chain_frames, step), atoms)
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
