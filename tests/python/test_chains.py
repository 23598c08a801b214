"""intruder.dumps and intruder.chains on hand-made dumps with known answers."""
import numpy as np
import pytest

from intruder import dumps
from intruder.paper import chains

ATOMS = """ITEM: TIMESTEP
100
ITEM: NUMBER OF ATOMS
4
ITEM: BOX BOUNDS pp pp ff
0 0.1
0 0.1
0 0.2
ITEM: ATOMS id x y z radius
1 0.095 0.05 0.05 0.005
2 0.005 0.05 0.05 0.005
3 0.015 0.05 0.05 0.005
4 0.005 0.05 0.06 0.005
"""

# chain 1: 1 -> 2 -> 3 (across the periodic boundary at x = 0.1); chain 2: 1 -> 2 -> 4
LOCAL = """ITEM: TIMESTEP
100
ITEM: NUMBER OF ENTRIES
4
ITEM: BOX BOUNDS pp pp ff
0 0.1
0 0.1
0 0.2
ITEM: ENTRIES c_ch[1] c_ch[2] c_ch[3] c_ch[4] c_ch[5]
1 1 2 10.0 10.0
1 2 3 8.0 8.0
2 1 2 10.0 10.0
2 2 4 6.0 4.2
"""


@pytest.fixture
def frames(tmp_path):
    (tmp_path / "atoms.dump").write_text(ATOMS)
    (tmp_path / "chains.dump").write_text(LOCAL)
    return (
        dumps.read_frames(tmp_path / "atoms.dump")[0],
        dumps.read_frames(tmp_path / "chains.dump")[0],
    )


def test_read_frames_parses_box_periodicity_and_columns(frames):
    atoms, local = frames
    assert atoms.step == 100
    assert atoms.periodic == (True, True, False)
    np.testing.assert_allclose(atoms.box, [[0, 0.1], [0, 0.1], [0, 0.2]])
    assert list(atoms.data.columns) == ["id", "x", "y", "z", "radius"]
    assert len(local.data) == 4


def test_segments_use_the_minimum_image_across_the_periodic_boundary(frames):
    atoms, local = frames
    segs = chains.segments(local, atoms)
    first = segs.iloc[0]  # 1 (x = 0.095) -> 2 (x = 0.005 = 0.105 unwrapped)
    assert first["x1"] - first["x0"] == pytest.approx(0.010)
    lengths = np.hypot(segs["x1"] - segs["x0"], segs["z1"] - segs["z0"])
    np.testing.assert_allclose(lengths, 0.010, rtol=1e-12)  # all touching grains, 1 diameter apart


def test_side_view_colours_lines_by_force(frames):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    atoms, local = frames
    fig, ax = plt.subplots()
    lines = chains.plot_side_view(ax, atoms, chains.segments(local, atoms), force_max=20.0)
    assert len(lines.get_segments()) == 4
    np.testing.assert_allclose(lines.get_array(), [10, 8, 10, 6])
    assert lines.get_clim() == (0.0, 20.0)
    plt.close(fig)


def test_missing_atom_is_an_error(frames):
    atoms, local = frames
    atoms.data = atoms.data[atoms.data["id"] != 4]
    with pytest.raises(ValueError, match="not in the atom dump"):
        chains.segments(local, atoms)


def test_bad_dump_header_is_an_error(tmp_path):
    (tmp_path / "bad.dump").write_text("ITEM: NOPE\n")
    with pytest.raises(ValueError, match="expected 'ITEM: TIMESTEP'"):
        dumps.read_frames(tmp_path / "bad.dump")


def _read_vtp(path):
    """The file through VTK's own XML reader (python3-vtk9): what ParaView reads. Fails on
    any error the reader reports."""
    vtk = pytest.importorskip("vtkmodules.vtkIOXML", reason="python3-vtk9 (scripts/setup.sh)")
    from vtkmodules.vtkCommonCore import vtkCommand

    errors = []
    reader = vtk.vtkXMLPolyDataReader()
    reader.AddObserver(vtkCommand.ErrorEvent, lambda obj, ev: errors.append(ev))
    reader.SetFileName(str(path))
    reader.Update()
    assert not errors, f"{path}: VTK could not read it"
    return reader.GetOutput()


def _arrays(data) -> dict:
    from vtkmodules.util.numpy_support import vtk_to_numpy

    return {
        data.GetArrayName(i): vtk_to_numpy(data.GetArray(i))
        for i in range(data.GetNumberOfArrays())
    }


def test_paraview_series_holds_the_grains_and_chains_of_every_frame(tmp_path, frames):
    """write_series on two hand-made frames, read back by VTK's reader: every grain with its
    named fields, every chain contact a line between its two grains with |F|, and the .pvd's
    times counted from the drag's first frame (series.csv's time_s), not from step 0."""
    import xml.etree.ElementTree as ET
    from vtkmodules.util.numpy_support import vtk_to_numpy

    atoms, local = frames
    full = atoms.data.assign(
        type=[2, 1, 1, 1],
        vx=[0.5, 0, 0, 0],
        vy=0.0,
        vz=0.0,
        fx=[1.5, -0.5, 0, 0],
        fy=0.0,
        fz=0.0,
        omegax=0.0,
        omegay=[3.0, 0, 0, -2.0],
        omegaz=0.0,
    )
    first = dumps.Frame(100, atoms.box, atoms.periodic, full)
    later_atoms = dumps.Frame(200, atoms.box, atoms.periodic, full.assign(x=full["x"] * 0.5))
    later_local = dumps.Frame(200, local.box, local.periodic, local.data.iloc[:2])
    pvd = chains.write_series(tmp_path / "vtk", [first, later_atoms], [local, later_local], dt=1e-5)
    sets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    assert [(d.get("timestep"), d.get("part"), d.get("file")) for d in sets] == [
        ("0", "0", "grains_100.vtp"),
        ("0", "1", "chains_100.vtp"),
        ("0.001", "0", "grains_200.vtp"),
        ("0.001", "1", "chains_200.vtp"),
    ]
    text = (tmp_path / "vtk" / "grains_200.vtp").read_bytes()
    assert b'compressor="vtkZLibDataCompressor"' in text and b'format="appended"' in text
    grains = _read_vtp(tmp_path / "vtk" / "grains_200.vtp")
    assert grains.GetNumberOfPoints() == 4 and grains.GetNumberOfVerts() == 1  # one poly-vertex
    np.testing.assert_allclose(
        vtk_to_numpy(grains.GetPoints().GetData())[:, 0], 0.5 * atoms.data["x"], rtol=1e-7
    )
    fields = _arrays(grains.GetPointData())
    assert set(fields) == {
        "id",
        "type",
        "radius_m",
        "velocity_m_s",
        "force_N",
        "angular_velocity_rad_s",
    }
    np.testing.assert_array_equal(fields["id"], [1, 2, 3, 4])
    np.testing.assert_array_equal(fields["type"], [2, 1, 1, 1])
    np.testing.assert_allclose(fields["radius_m"], 0.005, rtol=1e-7)
    np.testing.assert_allclose(fields["velocity_m_s"][0], [0.5, 0, 0])
    np.testing.assert_allclose(fields["force_N"][:, 0], [1.5, -0.5, 0, 0])
    np.testing.assert_allclose(fields["angular_velocity_rad_s"][:, 1], [3.0, 0, 0, -2.0])
    lines = _read_vtp(tmp_path / "vtk" / "chains_100.vtp")
    assert lines.GetNumberOfLines() == 4
    cells = _arrays(lines.GetCellData())
    np.testing.assert_allclose(cells["force_N"], [10, 8, 10, 6])
    np.testing.assert_allclose(cells["force_axis_N"], [10, 8, 10, 4.2], rtol=1e-7)
    np.testing.assert_array_equal(cells["chain"], [1, 1, 2, 2])
    np.testing.assert_array_equal(cells["id_from"], [1, 2, 1, 2])
    np.testing.assert_array_equal(cells["id_to"], [2, 3, 2, 4])
    # line k joins point k (the grain nearer the intruder) and point k + n
    np.testing.assert_array_equal(
        vtk_to_numpy(lines.GetLines().GetConnectivityArray()), [0, 4, 1, 5, 2, 6, 3, 7]
    )
    assert _read_vtp(tmp_path / "vtk" / "chains_200.vtp").GetNumberOfLines() == 2


def test_the_vtk_check_fails_on_a_damaged_file(tmp_path, frames):
    """The reader check above can fail: a frame whose compressed data is cut short is refused."""
    atoms, _ = frames
    path = tmp_path / "g.vtp"
    chains.write_vtp_grains(path, atoms)
    assert _read_vtp(path).GetNumberOfPoints() == 4
    data = path.read_bytes()
    path.write_bytes(data[: data.index(b"_", data.index(b"<AppendedData")) + 60])
    with pytest.raises(AssertionError, match="could not read"):
        _read_vtp(path)


def test_the_drag_timestep_comes_from_drag_txt_else_the_log(tmp_path):
    (tmp_path / "log.liggghts").write_text(
        "drag.in: parametric, K = 1000 N/m, V = 1 m/s, from x = 0.02 "
        "to x_stop = 0.05 m, dt = 1.90183465152136e-05 s\n"
    )
    assert chains.drag_timestep(tmp_path) == 1.90183465152136e-05
    (tmp_path / "drag.txt").write_text("drag_time_s = 0.1\ntimestep_s = 2e-05\n")
    assert chains.drag_timestep(tmp_path) == 2e-05
    with pytest.raises(ValueError, match="give --dt"):
        chains.drag_timestep(tmp_path / "nothing")


def test_grains_are_written_in_id_order_and_only_the_fields_asked_for(tmp_path, frames):
    from vtkmodules.util.numpy_support import vtk_to_numpy

    atoms, _ = frames
    shuffled = dumps.Frame(100, atoms.box, atoms.periodic, atoms.data.iloc[[2, 0, 3, 1]])
    chains.write_vtp_grains(tmp_path / "g.vtp", shuffled, ["id"])
    grains = _read_vtp(tmp_path / "g.vtp")
    assert set(_arrays(grains.GetPointData())) == {"id"}
    np.testing.assert_array_equal(_arrays(grains.GetPointData())["id"], [1, 2, 3, 4])
    np.testing.assert_allclose(
        vtk_to_numpy(grains.GetPoints().GetData())[:, 0], atoms.data["x"], rtol=1e-7
    )
    with pytest.raises(ValueError, match="no grain field.*force_N"):
        chains.write_vtp_grains(tmp_path / "g.vtp", atoms, ["force_N"])  # the dump has no fx fy fz


def test_figure_chains_refuses_to_write_nothing_and_needs_a_timestep(tmp_path, frames, capsys):
    from intruder.paper import figure_chains

    (tmp_path / "atoms.dump").write_text(ATOMS)
    (tmp_path / "chains.dump").write_text(LOCAL)
    args = ["--atoms", str(tmp_path / "atoms.dump"), "--chains", str(tmp_path / "chains.dump")]
    for extra, message in (
        ([], "nothing to write"),
        (["--pvd", str(tmp_path / "vtk")], "give --dt"),
    ):
        with pytest.raises(SystemExit) as stop:
            figure_chains.main(args + extra)
        assert stop.value.code == 2 and message in capsys.readouterr().err
    (tmp_path / "drag.txt").write_text("timestep_s = 1e-05\n")
    assert figure_chains.main(args + ["--pvd", str(tmp_path / "vtk")]) == 0
    assert "dt = 1e-05 s" in capsys.readouterr().out and (tmp_path / "vtk" / "drag.pvd").exists()
