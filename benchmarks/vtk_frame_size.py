#!/usr/bin/env python3
"""Size of one grain frame of a drag: LIGGGHTS' text dump against the binary (zlib) XML VTK
that intruder-figure-chains writes, with every field and with fewer; each VTK file read back
by VTK's own reader (python3-vtk9), its points and fields compared with the dump.

    .venv/bin/python benchmarks/vtk_frame_size.py --drag DRAG_DIR [--out results/vtk_frame_size.md]

DRAG_DIR holds a drag run with frames (drag.in -var dump_every N: atoms.dump), e.g. one drag of
the paper's domain with the decks' defaults (27 546 grains and the intruder):

    .venv/bin/python -c "from pathlib import Path; from intruder.seeds import packing_seeds; \
      from intruder.stage import run_stage; \
      run_stage('settle', 'runs/vtkframe/settle', {'setup': 'parametric', **packing_seeds(0)}); \
      run_stage('drag', 'runs/vtkframe/drag', {'setup': 'parametric', 'K': 100000, 'V': 32, \
        'dump_every': 20, 'packing': Path('runs/vtkframe/settle/packing.restart').resolve()})"
"""
from __future__ import annotations

import argparse
import lzma
import sys
import tempfile
import zlib
from pathlib import Path

import numpy as np

from intruder import dumps
from intruder.paper import chains

SETS = {
    "every field (id, type, radius_m, velocity_m_s, force_N, angular_velocity_rad_s)": None,
    "without the per-grain net force": [
        "id",
        "type",
        "radius_m",
        "velocity_m_s",
        "angular_velocity_rad_s",
    ],
    "id, type, radius_m, velocity_m_s": ["id", "type", "radius_m", "velocity_m_s"],
}


def read_back(path: Path, frame) -> tuple[int, list[str]]:
    """Points and field names as VTK reads them; the positions and velocities checked against
    the dump to Float32's precision (raises on a difference or a reader error)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkCommand
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    errors = []
    reader = vtkXMLPolyDataReader()
    reader.AddObserver(vtkCommand.ErrorEvent, lambda obj, ev: errors.append(ev))
    reader.SetFileName(str(path))
    reader.Update()
    if errors:
        raise RuntimeError(f"{path}: VTK's reader reported an error")
    out = reader.GetOutput()
    data = frame.data.sort_values("id")
    np.testing.assert_allclose(
        vtk_to_numpy(out.GetPoints().GetData()), data[["x", "y", "z"]], rtol=1e-6
    )
    pd = out.GetPointData()
    names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
    if "velocity_m_s" in names:
        np.testing.assert_allclose(
            vtk_to_numpy(pd.GetArray("velocity_m_s")),
            data[["vx", "vy", "vz"]],
            rtol=1e-6,
            atol=1e-30,
        )
    return out.GetNumberOfPoints(), names


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--drag", type=Path, required=True, help="a drag folder with atoms.dump")
    p.add_argument("--out", type=Path, help="write the Markdown table here (default: stdout)")
    p.add_argument(
        "--previous",
        type=Path,
        help="also measure the ASCII XML VTK writer this replaced: "
        "its postproc/intruder/paper/chains.py from git's history, its relative imports "
        "made absolute (from intruder import plotstyle; from intruder.dumps import Frame)",
    )
    a = p.parse_args(argv)
    text = (a.drag / "atoms.dump").read_text()
    frames = dumps.read_frames(a.drag / "atoms.dump")
    frame = frames[-1]
    ascii_bytes = len(text) - text.rindex("ITEM: TIMESTEP")
    rows = [
        f"| LIGGGHTS text dump (`dump custom`, 15 columns, 6 significant digits) | {ascii_bytes / 1e6:.2f} | 1 |"
    ]
    if a.previous:  # the ASCII XML VTK writer these files replaced (grains without type and spin)
        sys.path.insert(0, str(a.previous.parent))
        old = __import__(a.previous.stem)
        with tempfile.TemporaryDirectory() as tmp:
            old.write_vtp_grains(Path(tmp) / "old.vtp", frame)
            size = (Path(tmp) / "old.vtp").stat().st_size
        rows.append(
            f"| ASCII XML VTK (the writer this replaced: id, radius, velocity, force) | "
            f"{size / 1e6:.2f} | {ascii_bytes / size:.1f} |"
        )
    with tempfile.TemporaryDirectory() as tmp:
        for label, fields in SETS.items():
            path = Path(tmp) / "grains.vtp"
            chains.write_vtp_grains(path, frame, fields)
            n, names = read_back(path, frame)
            assert n == len(frame.data)
            size = path.stat().st_size
            rows.append(
                f"| binary XML VTK, zlib: {label} | {size / 1e6:.2f} | {ascii_bytes / size:.1f} |"
            )
    cols = [
        frame.data[c].to_numpy(np.float32).tobytes()
        for c in frame.data.columns
        if c not in ("id", "type", "radius")
    ]
    floats = sum(len(zlib.compress(c, 9)) for c in cols)
    floats_xz = sum(len(lzma.compress(c, preset=9)) for c in cols)
    report = "\n".join(
        [
            f"# One grain frame of a drag: text dump against binary VTK "
            f"({len(frame.data) - 1} grains and the intruder)",
            "",
            f"`.venv/bin/python benchmarks/vtk_frame_size.py --drag {a.drag}"
            + (f" --previous {a.previous.name}" if a.previous else "")
            + "` (the drag: the docstring of",
            "benchmarks/vtk_frame_size.py). The last frame of its atoms.dump; every VTK file is read back by",
            "VTK's XMLPolyDataReader (python3-vtk9) and its positions and velocities agree with the dump.",
            "",
            "| file | MB | smaller by |",
            "| --- | --- | --- |",
            *rows,
            "",
            f"The 12 float columns (x, v, F, omega) as Float32 alone take {floats / 1e6:.2f} MB with zlib (level 9)",
            f"and {floats_xz / 1e6:.2f} MB with xz: the dump's 6 significant digits leave ~3.5 bytes of each",
            "4-byte float incompressible, so a frame with every field cannot be written losslessly in",
            "under 1 MB; `intruder-figure-chains --grain-fields` writes fewer fields.",
            "",
        ]
    )
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(report)
    sys.stdout.write(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
