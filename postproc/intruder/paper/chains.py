"""Strong force chains from ``compute force/chains``: the picture of Fig. 5.

The compute's local array (one row per chain contact: chain index, atom id
of the grain nearer the intruder, atom id of the next grain, |F|, F_x) is
written with ``dump local``; the grain positions with ``dump custom ... id x y
z radius``. :func:`segments` joins the two; :func:`plot_side_view` draws the
bed seen from the side (x-z) with the chains as lines coloured by contact
force, as in Fig. 5 of the paper; :func:`write_series` writes a whole drag (grains and
chains of every frame) as binary, zlib-compressed XML VTK PolyData files with a ``.pvd``
index that ParaView opens as one time series, its times counted from the drag's start
(docs/visualise.md). The local dump's columns (``c_chains[1]`` ... ``c_chains[5]``:
LIGGGHTS 3.8's ``dump local`` cannot name them) get their names in :func:`chain_table`.
"""
from __future__ import annotations

import zlib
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


def plot_side_view(
    ax,
    atoms: Frame,
    segs: pd.DataFrame,
    intruder_id: int = 1,
    force_max: float = 1000.0,
    cmap=None,
    slab: float | None = None,
):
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
    ax.add_patch(
        Circle(
            (intr["x"], intr["z"]),
            intr["radius"],
            facecolor="orange",
            edgecolor="k",
            linewidth=0.5,
            zorder=3,
        )
    )
    lines = LineCollection(
        segs[["x0", "z0", "x1", "z1"]].to_numpy().reshape(-1, 2, 2),
        cmap=cmap or plotstyle.force_cmap(),
        linewidths=1.8,
        zorder=4,
    )
    lines.set_array(segs["force"].to_numpy())
    lines.set_clim(0.0, force_max)
    ax.add_collection(lines)
    ax.set_xlim(atoms.box[0])
    ax.set_ylim(0.0, max(shown["z"].max() + shown["radius"].max(), intr["z"] + intr["radius"]))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    return lines


#: VTK XML type names of the numpy types written
_VTK_TYPES = {
    np.dtype(np.float32): "Float32",
    np.dtype(np.float64): "Float64",
    np.dtype(np.int32): "Int32",
    np.dtype(np.int64): "Int64",
    np.dtype(np.uint8): "UInt8",
}
#: uncompressed bytes per zlib block (VTK's reader takes any size; larger blocks compress better)
_BLOCK = 1 << 16


class _Appended:
    """The arrays of one VTK XML file as zlib-compressed binary blocks in its AppendedData
    section (``compressor="vtkZLibDataCompressor"``, ``header_type="UInt64"``), the layout
    ParaView and VTK's readers read: per array a header (number of blocks, block size, size
    of the last block, compressed size of each block) and the compressed blocks."""

    def __init__(self):
        self.blob = bytearray()

    def array(self, name: str, values, components: int = 1, dtype=np.float32) -> str:
        data = np.ascontiguousarray(np.asarray(values), dtype=np.dtype(dtype).newbyteorder("<"))
        raw = data.tobytes()
        blocks = [raw[i : i + _BLOCK] for i in range(0, len(raw), _BLOCK)] or [b""]
        packed = [zlib.compress(b, 6) for b in blocks]
        last = len(blocks[-1]) if len(blocks[-1]) != _BLOCK else 0
        header = np.array([len(blocks), _BLOCK, last] + [len(c) for c in packed], dtype="<u8")
        offset = len(self.blob)
        self.blob += header.tobytes() + b"".join(packed)
        return (
            f'<DataArray type="{_VTK_TYPES[np.dtype(dtype)]}" Name="{name}" '
            f'NumberOfComponents="{components}" format="appended" offset="{offset}"/>\n'
        )

    def write(self, path: str | Path, piece: str) -> None:
        with open(path, "wb") as f:
            f.write(
                b'<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" '
                b'byte_order="LittleEndian" header_type="UInt64" compressor="vtkZLibDataCompressor">\n'
                + piece.encode()
                + b'<AppendedData encoding="raw">\n_'
                + bytes(self.blob)
                + b"\n</AppendedData>\n</VTKFile>\n"
            )


#: the point data of a grain frame: dump columns -> (VTK array name, numpy type); every
#: other numeric column of the dump is written too, under its own name, as Float32
GRAIN_FIELDS = (
    (("id",), "id", np.int32),
    (("type",), "type", np.int32),
    (("radius",), "radius_m", np.float32),
    (("vx", "vy", "vz"), "velocity_m_s", np.float32),
    (("fx", "fy", "fz"), "force_N", np.float32),
    (("omegax", "omegay", "omegaz"), "angular_velocity_rad_s", np.float32),
)
#: the cell data of a chain frame: CHAIN_COLUMNS -> VTK array name (one line per contact)
CHAIN_FIELDS = {
    "chain": "chain",
    "id_from": "id_from",
    "id_to": "id_to",
    "force": "force_N",
    "force_axis": "force_axis_N",
}


def grain_field_names(atoms: Frame) -> list[str]:
    """The VTK point-data names a frame of this dump can give (:data:`GRAIN_FIELDS` whose dump
    columns it has, then its other columns under their own names)."""
    d = atoms.data
    named = [name for cols, name, _ in GRAIN_FIELDS if all(c in d for c in cols)]
    used = {"x", "y", "z"} | {c for cols, _, _ in GRAIN_FIELDS for c in cols}
    return named + [c for c in d.columns if c not in used]


def write_vtp_grains(path: str | Path, atoms: Frame, fields: list[str] | None = None) -> None:
    """The grains of a frame as binary (zlib) XML VTK PolyData, the points in the order of
    their atom ids (point k is grain id k + 1 in a dump of ids 1..N) with one poly-vertex
    cell, and point data named by quantity and unit (:data:`GRAIN_FIELDS`: id, type,
    radius_m, velocity_m_s, force_N, angular_velocity_rad_s; any other dump column under its
    own name): `fields` of :func:`grain_field_names` (default: all). Floats as Float32: the
    text dump holds 6 significant digits, Float32 keeps 7. In ParaView a Point Gaussian or a
    Glyph (sphere, scaled by radius_m) shows the grains."""
    d = atoms.data.sort_values("id", kind="stable") if "id" in atoms.data else atoms.data
    n = len(d)
    available = grain_field_names(atoms)
    fields = available if fields is None else list(fields)
    unknown = [f for f in fields if f not in available]
    if unknown:
        raise ValueError(
            f"no grain field(s) {', '.join(unknown)} in this dump; it has {', '.join(available)}"
        )
    out = _Appended()
    points = out.array("Points", d[["x", "y", "z"]].to_numpy(), 3)
    arrays = ""
    spec = {name: (cols, dtype) for cols, name, dtype in GRAIN_FIELDS}
    for name in fields:
        cols, dtype = spec.get(name, ((name,), np.float32))
        values = d[list(cols)].to_numpy()
        arrays += out.array(name, values.round() if dtype is np.int32 else values, len(cols), dtype)
    # one poly-vertex cell holding every point: ParaView draws the points, at the cost of one
    # index per grain (a vertex cell each would add as many offsets again)
    verts = out.array("connectivity", np.arange(n), 1, np.int32) + out.array(
        "offsets", [n], 1, np.int32
    )
    scalars = ' Scalars="radius_m"' if "radius_m" in fields else ""
    out.write(
        path,
        f'<PolyData><Piece NumberOfPoints="{n}" NumberOfVerts="1" NumberOfLines="0" '
        'NumberOfStrips="0" NumberOfPolys="0">\n'
        f"<Points>{points}</Points>\n<PointData{scalars}>{arrays}</PointData>\n"
        f"<Verts>{verts}</Verts>\n</Piece></PolyData>\n",
    )


def write_vtp_chains(path: str | Path, segs: pd.DataFrame) -> None:
    """The chain contacts of a frame as binary (zlib) XML VTK PolyData: one line per contact,
    from the grain nearer the intruder (point k) to the next (point k + n), with cell data
    (:data:`CHAIN_FIELDS`) chain (index), id_from, id_to (the grains' atom ids), force_N (|F|)
    and force_axis_N (F along the drag axis)."""
    n = len(segs)
    out = _Appended()
    points = out.array(
        "Points",
        np.vstack(
            [segs[["x0", "y0", "z0"]].to_numpy(), segs[["x1", "y1", "z1"]].to_numpy()]
        ).reshape(-1, 3),
        3,
    )
    cells = "".join(
        out.array(
            name,
            segs[col].to_numpy(),
            1,
            np.int32 if col in ("chain", "id_from", "id_to") else np.float32,
        )
        for col, name in CHAIN_FIELDS.items()
    )
    lines = out.array(
        "connectivity", np.column_stack([np.arange(n), np.arange(n) + n]), 1, np.int32
    ) + out.array("offsets", 2 * np.arange(1, n + 1), 1, np.int32)
    out.write(
        path,
        f'<PolyData><Piece NumberOfPoints="{2 * n}" NumberOfVerts="0" NumberOfLines="{n}" '
        'NumberOfStrips="0" NumberOfPolys="0">\n'
        f'<Points>{points}</Points>\n<CellData Scalars="force_N">{cells}</CellData>\n'
        f"<Lines>{lines}</Lines>\n</Piece></PolyData>\n",
    )


def drag_timestep(folder: str | Path) -> float:
    """The timestep [s] of the drag whose outputs are in `folder`: ``timestep_s`` of its
    drag.txt, else the ``dt = ... s`` line drag.in prints into its log.liggghts (a drag still
    running or stopped). ValueError naming both files when neither has it."""
    import re

    folder = Path(folder)
    summary = folder / "drag.txt"
    if summary.exists():
        for line in summary.read_text().splitlines():
            key, _, value = line.partition("=")
            if key.strip() == "timestep_s":
                return float(value)
    log = folder / "log.liggghts"
    if log.exists():
        found = re.search(
            r"^drag\.in: .*, dt = ([0-9.eE+-]+) s$", log.read_text(errors="replace"), re.M
        )
        if found:
            return float(found.group(1))
    raise ValueError(
        f"no timestep in {summary} (timestep_s) or {log} (drag.in's 'dt = ... s' line): "
        "give --dt"
    )


def write_series(
    folder: str | Path,
    atom_frames: list[Frame],
    chain_frames: list[Frame],
    dt: float,
    grain_fields: list[str] | None = None,
) -> Path:
    """Every frame present in both dumps as grains_<step>.vtp and chains_<step>.vtp in
    `folder`, indexed by drag.pvd (part 0 the grains, part 1 the chains). The times are
    counted from the drag's start, as series.csv's time_s: (step - first step) x `dt`, the
    atom dump's first frame being the drag's first step (drag.in: ``dump_modify first yes``).
    `grain_fields`: the grains' point data (:func:`write_vtp_grains`; default all).
    Returns the .pvd path: ParaView opens it as one time series."""
    from ..dumps import frame_at

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    steps = [f.step for f in chain_frames if f.step in {a.step for a in atom_frames}]
    if not steps:
        raise ValueError("the atom and chain dumps share no step")
    start = min(f.step for f in atom_frames)
    entries = []
    for step in steps:
        atoms = frame_at(atom_frames, step)
        write_vtp_grains(folder / f"grains_{step}.vtp", atoms, grain_fields)
        write_vtp_chains(
            folder / f"chains_{step}.vtp", segments(frame_at(chain_frames, step), atoms)
        )
        t = (step - start) * dt
        entries += [
            f'<DataSet timestep="{t:.9g}" part="0" name="grains" file="grains_{step}.vtp"/>',
            f'<DataSet timestep="{t:.9g}" part="1" name="chains" file="chains_{step}.vtp"/>',
        ]
    pvd = folder / "drag.pvd"
    pvd.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
        "<!-- liggghts-intruder: a drag; timestep = time since the drag started [s] (as "
        "series.csv time_s); part 0 the grains, part 1 the strong force chains -->\n"
        "<Collection>\n" + "\n".join(entries) + "\n</Collection>\n</VTKFile>\n"
    )
    return pvd
