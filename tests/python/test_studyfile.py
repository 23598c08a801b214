"""intruder.studyfile and `intruder-study export`: one NetCDF file per study. From a compact
archive (a part of results/study/laptop4, copied): the reader gives back exactly the measures
table of archive.study_measures, xarray reads each drag's series with its units at the
archive's values, and the export refuses what it cannot place. From a study folder (the ci
study, written and read from an installed copy): test_install.py."""
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder import archive, studyfile
from intruder.study import export, runner

REPO = Path(__file__).resolve().parents[2]
LAPTOP4 = REPO / "results" / "study" / "laptop4"
# two cases on every packing, and a slow drag of packing 0 whose series was downsampled
KEYS = [f"{case}/p0{p}" for case in ("k1000_v0.25", "k100000_v32") for p in range(4)] + [
    "k100_v1/p00"
]


@pytest.fixture(scope="module")
def part(tmp_path_factory):
    if not LAPTOP4.is_dir():
        pytest.skip(f"{LAPTOP4}: not in this checkout")
    root = tmp_path_factory.mktemp("laptop4")
    for key in KEYS + ["packings/p00"]:
        target = archive.path_for(root, key)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(archive.path_for(LAPTOP4, key), target)
    nc = export.export(root / "part.nc", archive_dir=root, argv=["export", "--archive", str(root)])
    return root, nc


def test_the_reader_gives_back_the_archives_measures_table(part):
    root, nc = part
    expected = archive.study_measures(root)
    assert len(expected) == len(KEYS)
    pd.testing.assert_frame_equal(studyfile.measures(nc), expected)


def test_xarray_reads_every_drag_at_the_archives_values_with_units(part):
    import xarray as xr

    root, nc = part
    ds = xr.open_dataset(nc)
    assert dict(ds.sizes)["packing"] == 4 and list(ds.K.values) == [100.0, 1000.0, 100000.0]
    assert ds.attrs["source_kind"].startswith("compact archive") and ds.attrs["drags"] == len(KEYS)
    assert ds.series_tension_N.attrs["units"] == "N" and ds.mean_froude.attrs["units"] == "1"
    assert ds.series_intruder_vx_m_s.attrs["units"] == "m s-1" and ds.V.attrs["units"] == "m s-1"
    for key in KEYS:
        rec = archive.load(root, key)
        case, p = key.split("/")
        k, v = (float(x[1:]) for x in case.split("_"))
        run = dict(packing=int(p[1:]), K=k, V=v)
        t = ds.series_time_s.sel(**run)
        tension = ds.series_tension_N.sel(**run)[t.notnull()].values
        assert len(tension) == len(rec["series"])
        # the archive keeps 6 significant digits; stored as float32 they print back the same
        assert [f"{x:.6g}" for x in tension] == [f"{x:.6g}" for x in rec["series"]["tension_N"]]
        # every sample sits at the common axis point nearest its own time
        axis = ds.time[t.notnull()].values
        assert np.all(np.abs(axis - t[t.notnull()].values) <= ds.attrs["sampling_interval_s"] / 2)
        assert float(ds.mean_tension_N.sel(**run)) == rec["measures"]["mean_tension_N"]
        assert str(ds.run_key.sel(**run).values) == key
    # a case of the grid not in the file: NaN and an empty key
    assert np.isnan(float(ds.mean_tension_N.sel(packing=1, K=100.0, V=1.0)))
    assert str(ds.run_key.sel(packing=1, K=100.0, V=1.0).values) == ""
    assert list(ds.packing_seed.values) == [10007, 10037, 10061, 10069]


def test_the_export_refuses_a_run_it_cannot_place(tmp_path, part):
    root, _ = part
    nested = tmp_path / "reconcile"
    target = archive.path_for(nested, "d25/k1000_v8/p00")
    target.parent.mkdir(parents=True)
    shutil.copy(archive.path_for(root, "k1000_v0.25/p00"), target)
    with pytest.raises(export.ExportError, match="give the folder that holds the case folders"):
        export.export(tmp_path / "x.nc", archive_dir=nested)
    records = export.archive_records(root)
    with pytest.raises(
        ValueError, match=r"k1000_v0.25/p00: \(packing 0, K 1000, V 0.25\) is not in"
    ):
        studyfile.to_dataset(
            [r for r in records if r["row"]["key"] == "k1000_v0.25/p00"], [0], [1000.0], [32.0], {}
        )


def test_a_downsampled_drag_alone_keeps_every_sample_on_its_own_axis_point(part):
    """The axis is the shortest step of any run: a drag whose archive kept every ~8th row
    (unevenly: 3 or 4 samples apart) alone gets an axis on which no two samples meet."""
    root, _ = part
    rec = [r for r in export.archive_records(root) if r["row"]["key"] == "k1000_v0.25/p00"]
    ds = studyfile.to_dataset(rec, [0], [1000.0], [0.25], {})
    t = ds.series_time_s.sel(packing=0, K=1000.0, V=0.25)
    assert int(t.notnull().sum()) == len(rec[0]["series"]) == 400
    assert np.all(
        np.abs(ds.time[t.notnull()].values - t[t.notnull()].values)
        <= ds.attrs["sampling_interval_s"] / 2
    )


def test_the_export_command_names_what_is_missing(tmp_path, capsys):
    assert runner.main(["export", "--archive", str(tmp_path)]) == 2
    assert "give --out FILE.nc" in capsys.readouterr().err
    assert (
        runner.main(
            ["export", "--archive", str(tmp_path / "none"), "--out", str(tmp_path / "a.nc")]
        )
        == 2
    )
    assert "no such folder" in capsys.readouterr().err
    assert runner.main(["export", "--study", str(tmp_path)]) == 2
    assert "no study there" in capsys.readouterr().err
    bad = tmp_path / "bad.nc"
    bad.write_text("not NetCDF")
    with pytest.raises(Exception, match="not a readable study file"):
        studyfile.measures(bad)
