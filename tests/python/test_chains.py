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
    return dumps.read_frames(tmp_path / "atoms.dump")[0], dumps.read_frames(tmp_path / "chains.dump")[0]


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


def test_vtk_file_has_one_line_per_contact(tmp_path, frames):
    atoms, local = frames
    segs = chains.segments(local, atoms)
    path = tmp_path / "c.vtk"
    chains.write_vtk(path, segs)
    text = path.read_text().splitlines()
    assert "POINTS 8 double" in text
    assert "LINES 4 12" in text
    assert "CELL_DATA 4" in text
    forces = text[text.index("SCALARS force double 1") + 2:][:4]
    np.testing.assert_allclose([float(v) for v in forces], [10, 8, 10, 6])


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


def _xml_values(element, name):
    array = next(a for a in element.iter("DataArray") if a.get("Name") == name)
    return np.array([float(v) for v in array.text.split()])


def test_paraview_series_holds_the_grains_and_chains_of_every_frame(tmp_path, frames):
    import xml.etree.ElementTree as ET
    atoms, local = frames
    later_atoms = dumps.Frame(200, atoms.box, atoms.periodic, atoms.data.assign(x=atoms.data["x"] * 0.5))
    later_local = dumps.Frame(200, local.box, local.periodic, local.data.iloc[:2])
    pvd = chains.write_series(tmp_path / "vtk", [atoms, later_atoms], [local, later_local], dt=1e-5)
    sets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    assert [(d.get("timestep"), d.get("part"), d.get("file")) for d in sets] == [
        ("0.001", "0", "grains_100.vtp"), ("0.001", "1", "chains_100.vtp"),
        ("0.002", "0", "grains_200.vtp"), ("0.002", "1", "chains_200.vtp")]
    grains = ET.parse(tmp_path / "vtk" / "grains_200.vtp").getroot()
    assert grains.find(".//Piece").get("NumberOfPoints") == "4"
    np.testing.assert_allclose(_xml_values(grains, "points").reshape(-1, 3)[:, 0],
                               0.5 * atoms.data["x"], rtol=1e-9)
    np.testing.assert_allclose(_xml_values(grains, "radius"), 0.005)
    first = ET.parse(tmp_path / "vtk" / "chains_100.vtp").getroot()
    assert first.find(".//Piece").get("NumberOfLines") == "4"
    np.testing.assert_allclose(_xml_values(first, "force"), [10, 8, 10, 6])
    # line k joins point k (the grain nearer the intruder) and point k + n
    np.testing.assert_array_equal(_xml_values(first, "connectivity"), [0, 4, 1, 5, 2, 6, 3, 7])
    assert ET.parse(tmp_path / "vtk" / "chains_200.vtp").getroot().find(".//Piece").get("NumberOfLines") == "2"
