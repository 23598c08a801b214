"""Fig. 5's measures from a drag's dumps (drag.in -var dump_every N): where the strong force
chains lie relative to the intruder, and how strong they are.

For every frame of ``chains.dump`` (compute force/chains' local array) and ``atoms.dump``
(the grains): the *front share*, the share of the strong chains' grains (the intruder left
out) whose centre lies ahead of the intruder's along the drag (x, minimum image in a periodic
box), and the largest contact force of the chains. The paper's Fig. 5: at rest (t = 0) chains
"both in front of and behind" the intruder; once it moves "mostly in front".

:func:`frame_table` gives one row per frame; :func:`measures` reduces it to the drag's
``front_share_rest`` (the bed before the drag, atoms_rest.dump and chains_rest.dump; without
them the first frame with chains, before the intruder has moved 0.05 δ),
``front_share_moving`` (the mean over the frames in
which the intruder has moved at least one grain diameter and not yet reached x_stop) and
``max_chain_force_N``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import dumps

#: the intruder is at rest while it has moved less than this many grain diameters
REST_DELTA = 0.05


def frame_table(atoms_dump: Path, chains_dump: Path, intruder_id: int = 1) -> pd.DataFrame:
    """Columns: step, intruder_x_m, chains, chain_grains, front_share, max_chain_force_N."""
    atoms = {f.step: f for f in dumps.read_frames(atoms_dump)}
    rows = []
    for frame in dumps.read_frames(chains_dump):
        if frame.step not in atoms:
            continue
        a = atoms[frame.step]
        pos = a.data.set_index(a.data["id"].round().astype(int))
        if intruder_id not in pos.index:
            raise ValueError(f"{atoms_dump}: no atom {intruder_id} (the intruder) at step {frame.step}")
        x_i = float(pos.loc[intruder_id, "x"])
        local = frame.data.to_numpy(dtype=float)
        if local.size == 0:
            rows.append({"step": frame.step, "intruder_x_m": x_i, "chains": 0, "chain_grains": 0,
                         "front_share": np.nan, "max_chain_force_N": 0.0})
            continue
        # columns: chain index, id nearer the intruder, next id, |F|, F along the drag
        ids = set(local[:, 1].round().astype(int)) | set(local[:, 2].round().astype(int))
        ids.discard(intruder_id)
        ids = sorted(i for i in ids if i in pos.index)
        dx = pos.loc[ids, "x"].to_numpy(dtype=float) - x_i
        if a.periodic[0]:
            length = a.box[0, 1] - a.box[0, 0]
            dx -= length * np.round(dx / length)
        rows.append({"step": frame.step, "intruder_x_m": x_i, "chains": len(set(local[:, 0].round())),
                     "chain_grains": len(ids), "front_share": float(np.mean(dx > 0)) if len(ids) else np.nan,
                     "max_chain_force_N": float(local[:, 3].max())})
    return pd.DataFrame(rows)


def measures(table: pd.DataFrame, delta: float, x_stop: float) -> dict:
    """The drag's Fig. 5 measures from :func:`frame_table`."""
    nan = float("nan")
    if table.empty:
        return {"front_share_rest": nan, "front_share_moving": nan, "max_chain_force_N": nan, "frames": 0}
    t = table.sort_values("step")
    x0 = float(t["intruder_x_m"].iloc[0])
    moved = t["intruder_x_m"] - x0
    # the dump's first frame (the drag's start) comes before the compute's first evaluation:
    # at rest is the first evaluated frame, while the intruder has moved less than REST_DELTA
    rest = t[(t["chain_grains"] > 0) & (moved < REST_DELTA * delta)]
    moving = t[(moved >= delta) & (t["intruder_x_m"] < x_stop)]
    return {"front_share_rest": float(rest["front_share"].iloc[0]) if len(rest) else nan,
            "front_share_moving": float(moving["front_share"].mean()) if len(moving) else nan,
            "moving_frames": int(len(moving)), "frames": int(len(t)),
            "max_chain_force_N": float(t["max_chain_force_N"].max())}


def drag_measures(folder: Path, summary: dict) -> dict:
    """Fig. 5's measures of a drag folder holding atoms.dump and chains.dump ({} otherwise);
    at rest from atoms_rest.dump and chains_rest.dump (the bed before the drag) where drag.in
    wrote them."""
    folder = Path(folder)
    if not ((folder / "atoms.dump").is_file() and (folder / "chains.dump").is_file()):
        return {}
    out = measures(frame_table(folder / "atoms.dump", folder / "chains.dump"),
                   summary["delta_m"], summary["x_stop_m"])
    if (folder / "atoms_rest.dump").is_file() and (folder / "chains_rest.dump").is_file():
        rest = frame_table(folder / "atoms_rest.dump", folder / "chains_rest.dump")
        out["front_share_rest"] = float(rest["front_share"].iloc[0]) if len(rest) else float("nan")
        out["max_chain_force_N"] = max(out["max_chain_force_N"], float(rest["max_chain_force_N"].max()))
    return out


#: Fig. 5's times [s]: the paper's (0, 0.22, 0.26) and a tenth of them
PAPER_TIMES = (0.0, 0.22, 0.26)
TENTH_TIMES = (0.0, 0.022, 0.026)


def draw(axes, folder: Path, times=TENTH_TIMES, force_max: float = 1000.0, slab: float = 0.03,
         z_top: float | None = 0.3) -> list:
    """Fig. 5 of a drag folder with frames: one side view per time of `times` (0: the bed
    before the drag, atoms_rest.dump; else the frame nearest that time since the drag's
    start, or a note that the drag was over). Returns the line collections drawn."""
    from . import chains
    folder = Path(folder)
    from .. import runs
    summary = runs.read_summary(folder / "drag.txt")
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
                ax.text(0.5, 0.5, f"t = {t:g} s: the drag was over\nat {summary['drag_time_s']:.3g} s",
                        transform=ax.transAxes, ha="center", va="center")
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

    from .. import plotstyle, runs
    p = argparse.ArgumentParser(description="Fig. 5: the strong chains of a drag at rest and moving")
    p.add_argument("folder", type=Path, help="a drag folder with atoms.dump and chains.dump")
    p.add_argument("--out", type=Path, required=True, help="figure file without extension (PNG and PDF)")
    p.add_argument("--force-max", type=float, default=1000.0, help="top of the colour scale [N]")
    a = p.parse_args(argv)
    if not (a.folder / "atoms.dump").is_file() or not (a.folder / "chains.dump").is_file():
        p.error(f"{a.folder}: no atoms.dump and chains.dump (run drag.in with -var dump_every N)")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plotstyle.use_style()
    summary = runs.read_summary(a.folder / "drag.txt")
    fig, axes = plt.subplots(1, 3, figsize=(plotstyle.DOUBLE, 2.9), layout="constrained")
    lines = draw(axes, a.folder, TENTH_TIMES, force_max=a.force_max)
    if lines:
        fig.colorbar(lines[-1], ax=axes.tolist(), label="contact force |F| (N)", shrink=0.8)
    plotstyle.panel_letters(axes)
    end = summary["drag_time_s"]
    fig.suptitle(f"k = {summary['K_N_per_m'] / 1000:g} kN/m, v = {summary['V_m_per_s']:g} m/s: "
                 f"the drag reached x = {summary['x_stop_m']:g} m after {end:.3g} s"
                 + (" (before the paper's 0.22 and 0.26 s)" if end < 0.22 else ""),
                 fontsize=plotstyle.FONT_PT)
    for path in plotstyle.save(fig, a.out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
