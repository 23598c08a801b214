"""intruder.archive: compact results round-trip, stay small, and the runners resume from them."""

import numpy as np
import pandas as pd

from intruder import archive
from intruder.files import RunFileError, write_json_atomic
from intruder.study import hypotheses
from intruder.study.runner import PROFILES, Run, Study


def fake_drag(folder, n=20000, k=1000.0, v=0.5):
    """A drag folder as drag.in leaves it: a long series, drag.txt, meta.json (status ok)."""
    folder.mkdir(parents=True)
    t = np.arange(n) * 5e-4
    x = 0.02 + v * t * 0.9
    cols = {
        "time_s": t,
        "tether_x_m": 0.02 + v * t,
        "intruder_x_m": x,
        "intruder_z_m": 0.1 + 0 * t,
        "intruder_vx_m_s": np.where(np.arange(n) % 50 < 10, 0.0, v),
        "tension_N": 25 + np.sin(t * 40),
        "f_intr_x_N": -(25 + np.sin(t * 40)),
        "contacts": 6 + 0 * t,
        "w_spring_J": 25 * (x - 0.02),
        "w_intruder_literal_J": -25 * (x - 0.02),
        "w_bulk_J": 25 * (x - 0.02),
        "w_bulk_fraction": 0.99 + 0 * t,
        "chains_short": 3 + (np.arange(n) % 7),
        "chains_long": 1 + 0 * t,
        "froude": 0.1 + 0 * t,
        "solid_fraction": 0.6 + 0 * t,
        "f_damp_x_N": 0.5 + 0 * t,
        "f_neigh_x_N": 5 + 0 * t,
        "d_visc_J": 1e-3 * t,
        "d_fric_J": 2e-3 * t,
    }
    pd.DataFrame(cols).to_csv(folder / "series.csv", index=False)
    (folder / "drag.txt").write_text(
        f"delta_m = 0.01\nx_start_m = 0.02\nx_stop_m = {x[-1] * 0.99}\n"
        f"K_N_per_m = {k}\nV_m_per_s = {v}\ndrag_time_s = {t[-1]}\n"
    )
    write_json_atomic(
        folder / "meta.json", {"stage": "drag", "status": "ok", "wall_time_s": 12.5, "ranks": 2}
    )
    return pd.DataFrame(cols)


def test_round_trip_keeps_the_measures_of_the_full_series_and_is_small(tmp_path):
    series = fake_drag(tmp_path / "run")
    path = archive.save(
        tmp_path / "arch", "k1000_v0.5/p00", tmp_path / "run", extra={"cpu_time_s": 20.0}
    )
    assert path.stat().st_size < 60_000  # a few tens of kB, not the 20 000-row series
    rec = archive.load(tmp_path / "arch", "k1000_v0.5/p00")
    assert len(rec["series"]) <= archive.MAX_ROWS and rec["series_rows"] == len(series)
    # the measures were taken from the full series, not the downsampled one
    assert rec["measures"]["window_samples"] > archive.MAX_ROWS
    assert (
        abs(
            rec["measures"]["mean_tension_N"]
            - series["tension_N"][series["intruder_x_m"] >= 0.04].mean()
        )
        < 0.1
    )
    assert abs(rec["measures"]["share_damping"] - 0.5 / 25) < 2e-3
    assert archive.core_hours(rec) == 20.0 / 3600  # CPU time where recorded, not wall x ranks
    df = archive.study_measures(tmp_path / "arch")
    assert list(df["key"]) == ["k1000_v0.5/p00"] and df["packing"].iloc[0] == "p00"


def test_extension_at_a_time_after_the_drag_ended_is_nan(tmp_path):
    s = pd.DataFrame(
        {
            "time_s": [0.0, 0.01, 0.02],
            "tether_x_m": [0.0, 0.08, 0.16],
            "intruder_x_m": [0.0, 0.05, 0.1],
        }
    )
    assert archive.extension_at(s, 0.015) == 0.045
    assert np.isnan(archive.extension_at(s, 0.22))


def test_study_resumes_from_the_archive_without_run_folders(tmp_path):
    study = Study(tmp_path / "study", PROFILES["ci"], archive=tmp_path / "arch")
    everything = study.pending()
    assert Run(0) in everything
    # archive every drag of packing 0 (as if an earlier sitting had run them) ...
    for r in everything:
        if not r.is_settle:
            fake_drag(tmp_path / "src" / r.key, n=200, k=r.k, v=r.v)
            archive.save(study.archive, r.key, tmp_path / "src" / r.key)
    # ... then nothing is left: not the drags, and not the settle they would have read
    assert study.pending() == []
    # without the archive the same study folder would run everything again
    assert Study(tmp_path / "study").pending() == everything


def test_hypothesis_jobs_skip_archived_drags_and_unneeded_settles():
    all_jobs = hypotheses.jobs_for(["d25", "d25_tether3d"], 1, set())
    settles = [j for j in all_jobs if j.hypothesis is None]
    assert [j.key for j in settles] == ["packings/d25/p00"]  # one packing read by both hypotheses
    done = {j.key for j in all_jobs if j.hypothesis == "d25"}
    left = hypotheses.jobs_for(["d25", "d25_tether3d"], 1, done)
    assert all(j.hypothesis in (None, "d25_tether3d") for j in left)
    done |= {j.key for j in left if j.hypothesis is not None}
    assert hypotheses.jobs_for(["d25", "d25_tether3d"], 1, done) == []


def test_hypothesis_table_pairs_the_traverse_ratio_by_packing(tmp_path):
    arch = tmp_path / "arch"
    # two packings; the stiff spring traverses in half the time on p00, in 0.8 of it on p01
    for p, (t1, t100) in enumerate(((2.0, 1.0), (2.0, 1.6))):
        for k, t in ((1000.0, t1), (100000.0, t100)):
            key = f"d25/k{k:g}_v0.25/p{p:02d}"
            n = int(t / 5e-4) + 1
            fake_drag(tmp_path / "src" / key, n=n, k=k, v=0.25)
            archive.save(arch, key, tmp_path / "src" / key)
    text = hypotheses.table(arch)
    row = next(
        line
        for line in text.splitlines()
        if line.split("|")[1:2] and line.split("|")[1].strip() == "d25"
    )
    # per packing 0.5 and 0.8: mean 0.65, sd 0.21, two packings
    assert "0.65 ± 0.21 (2)" in row


def test_an_archive_cut_short_is_not_a_finished_run(tmp_path):
    """A drag's archive cut short (a full disk, a copy that stopped) does not count: the drag is
    pending again, and the report names the file instead of reading it."""
    study = Study(tmp_path / "study", PROFILES["ci"], archive=tmp_path / "arch")
    drags = [r for r in study.pending() if not r.is_settle]
    for r in drags:
        fake_drag(tmp_path / "src" / r.key, n=200, k=r.k, v=r.v)
        archive.save(study.archive, r.key, tmp_path / "src" / r.key)
    assert study.pending() == []
    cut = archive.path_for(study.archive, drags[0].key)
    cut.write_bytes(cut.read_bytes()[:300])
    assert study.pending() == [Run(0), drags[0]]
    assert archive.keys(study.archive) - archive.keys(study.archive, verified=True) == {
        drags[0].key
    }
    import pytest

    with pytest.raises(RunFileError, match=f"{cut} is not a whole archive"):
        archive.study_measures(study.archive)
