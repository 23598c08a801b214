"""Strong force chains from ``compute force/chains``: the picture of Fig. 5.

The compute's local array (one row per chain contact: chain index, atom id
of the grain nearer the intruder, atom id of the next grain, |F|, F_x) is
written with ``dump local``; the grain positions with ``dump custom ... id x y
z radius``. :func:`segments` joins the two; :func:`plot_side_view` draws the
bed seen from the side (x-z) with the chains as lines coloured by contact
force, as in Fig. 5 of the paper; :func:`write_vtk` writes the chains as
legacy-VTK polylines that ParaView opens; :func:`write_series` writes a whole drag
(grains and chains of every frame) as XML VTK PolyData files with a ``.pvd`` index
that ParaView opens as one time series (docs/visualise.md).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .. import plotstyle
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
                   force_max: float = 1000.0, cmap=None, slab: float | None = None):
    """Side view (x horizontal, z vertical) of the bed with the strong chains.

    Grains are grey circles (only those within `slab` of the intruder in y,
    if given, like the paper's cut-away), the intruder orange, the chains
    lines coloured by |F| from 0 to `force_max` N on a perceptually uniform map
    (plotstyle.force_cmap(): the strongest contacts darkest; the paper's Fig. 5 uses
    jet). Returns the line collection (for a colour bar).
    """
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    data = atoms.data
    intr = data[data["id"].round().astype(int) == intruder_id].iloc[0]
    shown = data if slab is None else data[np.abs(data["y"] - intr["y"]) <= slab]
    grains = [Circle((r.x, r.z), r.radius) for r in shown.itertuples()]
    ax.add_collection(PatchCollection(grains, facecolor="0.92", edgecolor="0.7", linewidth=0.3))
    ax.add_patch(Circle((intr["x"], intr["z"]), intr["radius"], facecolor="orange",
                        edgecolor="k", linewidth=0.5, zorder=3))
    lines = LineCollection(segs[["x0", "z0", "x1", "z1"]].to_numpy().reshape(-1, 2, 2),
                           cmap=cmap or plotstyle.force_cmap(), linewidths=1.8, zorder=4)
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


def _xml_array(name: str, kind: str, values, components: int = 1) -> str:
    fmt = "{:d}" if kind.startswith("Int") else "{:.9g}"
    flat = " ".join(fmt.format(int(v) if kind.startswith("Int") else float(v))
                    for v in np.ravel(values))
    return (f'<DataArray type="{kind}" Name="{name}" NumberOfComponents="{components}" '
            f'format="ascii">{flat}</DataArray>\n')


def write_vtp_grains(path: str | Path, atoms: Frame) -> None:
    """The grains of a frame as XML VTK PolyData (one vertex per grain) with point data
    'radius' (m), 'id' and, where the dump has them, 'velocity' and 'force' vectors; in
    ParaView a Point Gaussian or Glyph (sphere, scaled by radius) shows the grains."""
    d = atoms.data
    n = len(d)
    points = d[["x", "y", "z"]].to_numpy()
    arrays = _xml_array("id", "Int64", d["id"].round())
    if "radius" in d:
        arrays += _xml_array("radius", "Float64", d["radius"])
    for name, cols in (("velocity", ["vx", "vy", "vz"]), ("force", ["fx", "fy", "fz"])):
        if all(c in d for c in cols):
            arrays += _xml_array(name, "Float64", d[cols].to_numpy(), 3)
    Path(path).write_text(
        '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n'
        f'<PolyData><Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" '
        'NumberOfStrips="0" NumberOfPolys="0">\n'
        f'<Points>{_xml_array("points", "Float64", points, 3)}</Points>\n'
        f'<PointData Scalars="radius">{arrays}</PointData>\n'
        f'<Verts>{_xml_array("connectivity", "Int64", np.arange(n))}'
        f'{_xml_array("offsets", "Int64", np.arange(1, n + 1))}</Verts>\n'
        '</Piece></PolyData>\n</VTKFile>\n')


def write_vtp_chains(path: str | Path, segs: pd.DataFrame) -> None:
    """The chain contacts of a frame as XML VTK PolyData: one line per contact, cell
    data 'force' (|F|, N), 'force_axis' (N) and 'chain' (index), as write_vtk."""
    n = len(segs)
    points = np.vstack([segs[["x0", "y0", "z0"]].to_numpy(), segs[["x1", "y1", "z1"]].to_numpy()])
    connectivity = np.column_stack([np.arange(n), np.arange(n) + n])
    cells = (_xml_array("force", "Float64", segs["force"]) + _xml_array("force_axis", "Float64", segs["force_axis"])
             + _xml_array("chain", "Int32", segs["chain"]))
    Path(path).write_text(
        '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n'
        f'<PolyData><Piece NumberOfPoints="{2 * n}" NumberOfVerts="0" NumberOfLines="{n}" '
        'NumberOfStrips="0" NumberOfPolys="0">\n'
        f'<Points>{_xml_array("points", "Float64", points, 3)}</Points>\n'
        f'<CellData Scalars="force">{cells}</CellData>\n'
        f'<Lines>{_xml_array("connectivity", "Int64", connectivity)}'
        f'{_xml_array("offsets", "Int64", 2 * np.arange(1, n + 1))}</Lines>\n'
        '</Piece></PolyData>\n</VTKFile>\n')


def write_series(folder: str | Path, atom_frames: list[Frame], chain_frames: list[Frame],
                 dt: float | None = None) -> Path:
    """Every frame present in both dumps as grains_<step>.vtp and chains_<step>.vtp in
    `folder`, indexed by drag.pvd (part 0 the grains, part 1 the chains; time = step x dt,
    or the step when dt is None). Returns the .pvd path: ParaView opens it as one
    time series."""
    from ..dumps import frame_at
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    steps = [f.step for f in chain_frames if f.step in {a.step for a in atom_frames}]
    if not steps:
        raise ValueError("the atom and chain dumps share no step")
    entries = []
    for step in steps:
        atoms = frame_at(atom_frames, step)
        write_vtp_grains(folder / f"grains_{step}.vtp", atoms)
        write_vtp_chains(folder / f"chains_{step}.vtp", segments(frame_at(chain_frames, step), atoms))
        t = step if dt is None else step * dt
        entries += [f'<DataSet timestep="{t:.9g}" part="0" file="grains_{step}.vtp"/>',
                    f'<DataSet timestep="{t:.9g}" part="1" file="chains_{step}.vtp"/>']
    pvd = folder / "drag.pvd"
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n'
                   + "\n".join(entries) + "\n</Collection>\n</VTKFile>\n")
    return pvd
