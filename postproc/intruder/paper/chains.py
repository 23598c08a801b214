"""Strong force chains from ``compute force/chains``: the picture of Fig. 5.

The compute's local array (one row per chain contact: chain index, atom id
of the grain nearer the intruder, atom id of the next grain, |F|, F_x) is
written with ``dump local``; the grain positions with ``dump custom ... id x y
z radius``. :func:`segments` joins the two; :func:`plot_side_view` draws the
bed seen from the side (x-z) with the chains as lines coloured by contact
force, as in Fig. 5 of the paper; :func:`write_vtk` writes the chains as
legacy-VTK polylines that ParaView opens.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..dumps import Frame

CHAIN_COLUMNS = ["chain", "id_from", "id_to", "force", "force_axis"]


def chain_table(local: Frame) -> pd.DataFrame:
    """The chain contacts of a dump-local frame with named columns.

    The compute's five local columns are renamed to CHAIN_COLUMNS in order,
    whatever the dump called them (c_ID[1] ... c_ID[5]).
    """
    if local.data.shape[1] != len(CHAIN_COLUMNS):
        raise ValueError(f"expected {len(CHAIN_COLUMNS)} local columns, got {local.data.shape[1]}")
    table = local.data.copy()
    table.columns = CHAIN_COLUMNS
    for c in ("chain", "id_from", "id_to"):
        table[c] = table[c].round().astype(int)
    return table


def segments(local: Frame, atoms: Frame) -> pd.DataFrame:
    """One row per chain contact with the positions of both grains.

    Columns: CHAIN_COLUMNS plus x0 y0 z0 (grain nearer the intruder) and
    x1 y1 z1 (next grain). The second end is the minimum image of the
    partner in periodic dimensions, so a segment never spans the box.
    """
    table = chain_table(local)
    pos = atoms.data.set_index(atoms.data["id"].round().astype(int))
    missing = set(table["id_from"]).union(table["id_to"]) - set(pos.index)
    if missing:
        raise ValueError(f"atoms {sorted(missing)[:5]} of the chains are not in the atom dump")
    p0 = pos.loc[table["id_from"], ["x", "y", "z"]].to_numpy()
    p1 = pos.loc[table["id_to"], ["x", "y", "z"]].to_numpy()
    length = atoms.box[:, 1] - atoms.box[:, 0]
    branch = p1 - p0
    for d in range(3):
        if atoms.periodic[d]:
            branch[:, d] -= length[d] * np.round(branch[:, d] / length[d])
    p1 = p0 + branch
    out = table.copy()
    out[["x0", "y0", "z0"]] = p0
    out[["x1", "y1", "z1"]] = p1
    return out


def plot_side_view(ax, atoms: Frame, segs: pd.DataFrame, intruder_id: int = 1,
                   force_max: float = 1000.0, cmap: str = "jet", slab: float | None = None):
    """Side view (x horizontal, z vertical) of the bed with the strong chains.

    Grains are grey circles (only those within `slab` of the intruder in y,
    if given, like the paper's cut-away), the intruder orange, the chains
    lines coloured by |F| from 0 (dark blue) to `force_max` N (red), as in
    Fig. 5. Returns the line collection (for a colour bar).
    """
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    data = atoms.data
    intr = data[data["id"].round().astype(int) == intruder_id].iloc[0]
    shown = data if slab is None else data[np.abs(data["y"] - intr["y"]) <= slab]
    grains = [Circle((r.x, r.z), r.radius) for r in shown.itertuples()]
    ax.add_collection(PatchCollection(grains, facecolor="0.85", edgecolor="0.6", linewidth=0.3))
    ax.add_patch(Circle((intr["x"], intr["z"]), intr["radius"], facecolor="orange",
                        edgecolor="k", linewidth=0.5, zorder=3))
    lines = LineCollection(segs[["x0", "z0", "x1", "z1"]].to_numpy().reshape(-1, 2, 2),
                           cmap=cmap, linewidths=2.0, zorder=4)
    lines.set_array(segs["force"].to_numpy())
    lines.set_clim(0.0, force_max)
    ax.add_collection(lines)
    ax.set_xlim(atoms.box[0])
    ax.set_ylim(0.0, max(shown["z"].max() + shown["radius"].max(), intr["z"] + intr["radius"]))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    return lines


def write_vtk(path: str | Path, segs: pd.DataFrame) -> None:
    """The chain contacts as a legacy-VTK POLYDATA file: one line per contact,
    cell data 'force' (|F|, N), 'force_axis' (N) and 'chain' (index)."""
    n = len(segs)
    points = np.vstack([segs[["x0", "y0", "z0"]].to_numpy(), segs[["x1", "y1", "z1"]].to_numpy()])
    with open(path, "w") as f:
        f.write("# vtk DataFile Version 3.0\nstrong force chains (compute force/chains)\nASCII\n")
        f.write("DATASET POLYDATA\n")
        f.write(f"POINTS {2 * n} double\n")
        for p in points:
            f.write(f"{p[0]:.9g} {p[1]:.9g} {p[2]:.9g}\n")
        f.write(f"LINES {n} {3 * n}\n")
        for k in range(n):
            f.write(f"2 {k} {k + n}\n")
        f.write(f"CELL_DATA {n}\n")
        for name in ("force", "force_axis", "chain"):
            kind = "int" if name == "chain" else "double"
            f.write(f"SCALARS {name} {kind} 1\nLOOKUP_TABLE default\n")
            for v in segs[name].to_numpy():
                f.write(f"{int(v)}\n" if kind == "int" else f"{v:.9g}\n")
