"""intruder.stage.run_stage: test-scale settle and drag of both setups, run by liggghts-intruder.

Each checks a number the physics fixes: the vertical stress at the intruder's
depth, measured from the contact forces, against the weight of the grains
above it (rho * phi * g * depth, with phi and depth measured by the window);
the work balance of the spring; the seeds; and that a failing run is marked
failed with its error line.
"""
import json

import numpy as np
import pandas as pd
import pytest

from intruder.files import read_summary
from intruder.seeds import packing_seeds, prime_above_10000
from intruder.stage import run_stage

pytestmark = [pytest.mark.driver, pytest.mark.slow]

# a small parametric bed: 8 x 8 diameters, intruder 4 cm above the base under 6 cm of grains
SMALL_PARAMETRIC = {
    "setup": "parametric",
    "n_cells_x": 8,
    "n_cells_y": 8,
    "cover": 0.06,
    "z_start": 0.04,
    "x_start": 2,
    "y_start": 4,
    "x_stop_d": 5,
}
# a short calibration box: 0.4 m long, the paper's 25 mm grains and 0.13 m of cover
SMALL_CALIBRATION = {"setup": "calibration", "box_x": 0.4, "x_stop_m": 0.2}


def test_prime_seeds_match_the_cpp_core():
    # common/parse.cpp seed_for_index: 10007, 10009, 10037 (tested in test_core)
    assert [prime_above_10000(i) for i in range(3)] == [10007, 10009, 10037]
    assert packing_seeds(1) == {"seed": 10037, "seed_sizes": 10039}


@pytest.fixture(scope="module")
def parametric(tmp_path_factory):
    root = tmp_path_factory.mktemp("parametric")
    settle = run_stage("settle", root / "packing", {**SMALL_PARAMETRIC, **packing_seeds(0)})
    drag = run_stage(
        "drag",
        root / "drag",
        {**SMALL_PARAMETRIC, "K": 1000, "V": 1.0, "packing": root / "packing" / "packing.restart"},
    )
    return settle, drag, root


def test_settle_writes_a_packing_and_a_complete_meta(parametric):
    settle, _, root = parametric
    assert settle["status"] == "ok", settle.get("error")
    meta = json.loads((root / "packing" / "meta.json").read_text())
    assert meta == json.loads(json.dumps(settle))
    assert (root / "packing" / "packing.restart").stat().st_size > 0
    assert meta["variables"]["seed"] == "10007"
    assert meta["liggghts_version"].startswith("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0")
    assert meta["grain_count"] > 500
    assert meta["wall_time_s"] > 0


def test_parametric_stress_at_the_intruder_is_the_weight_above(parametric):
    s = parametric[0]["summary"]
    expected = 2650 * s["solid_fraction_window"] * 9.81 * s["intruder_depth_m"]
    assert s["vertical_stress_at_intruder_Pa"] == pytest.approx(expected, rel=0.05)
    # the bed is where the deck put it: 6 cm of grains over the intruder, +- one grain
    assert s["intruder_depth_m"] == pytest.approx(0.06, abs=0.01)


def test_drag_series_has_every_column_and_the_work_balance_closes(parametric):
    _, drag, root = parametric
    assert drag["status"] == "ok", drag.get("error")
    series = pd.read_csv(root / "drag" / "series.csv")
    for column in (
        "time_s",
        "tension_N",
        "intruder_x_m",
        "w_spring_J",
        "w_bulk_fraction",
        "chains",
        "solid_fraction",
        "froude",
        "depth_m",
    ):
        assert column in series.columns
    # fixed sampling interval
    steps = np.diff(series["time_s"].to_numpy())
    np.testing.assert_allclose(steps, steps[0], rtol=1e-9)
    assert series["intruder_x_m"].iloc[-1] >= 0.05
    # W_puller = W_spring + 1/2 K e^2 (trapezoid identity of fix virtual/spring)
    e = series["tether_x_m"] - series["intruder_x_m"]
    np.testing.assert_allclose(
        series["w_puller_J"], series["w_spring_J"] + 0.5 * 1000 * e**2, rtol=1e-9, atol=1e-12
    )


def test_dump_every_writes_frames_that_agree_with_the_series(tmp_path, parametric):
    """drag.in -var dump_every 4: a frame at the start and every 4 samples; in each frame
    the intruder's x (dump custom) and the strong-chain count (dump local) are those of
    series.csv at that time; the frames make a ParaView series with one entry per frame."""
    from intruder import dumps
    from intruder.paper import chains

    root = parametric[2]
    meta = run_stage(
        "drag",
        tmp_path / "d",
        {
            **SMALL_PARAMETRIC,
            "K": 1000,
            "V": 1.0,
            "dump_every": 4,
            "packing": root / "packing" / "packing.restart",
        },
    )
    assert meta["status"] == "ok", meta.get("error")
    series = pd.read_csv(tmp_path / "d" / "series.csv")
    dt = read_summary(tmp_path / "d" / "drag.txt")["timestep_s"]
    atoms = dumps.read_frames(tmp_path / "d" / "atoms.dump")
    local = dumps.read_frames(tmp_path / "d" / "chains.dump")
    assert [f.step for f in atoms] == [f.step for f in local]
    # the first frame at the drag's first step; then one at every sample step that is a
    # multiple of 4 sampling intervals (LIGGGHTS schedules by the absolute step)
    start = atoms[0].step
    every = round((series["time_s"].iloc[1] - series["time_s"].iloc[0]) / dt)
    sample_steps = start + np.round(series["time_s"].to_numpy() / dt).astype(int)
    assert [f.step for f in atoms[1:]] == [int(s) for s in sample_steps if s % (4 * every) == 0]
    assert len(atoms) >= 1 + len(series) // 4
    for a, c in zip(atoms[1:], local[1:]):
        row = series.iloc[int(np.argmin(np.abs(series["time_s"] - (a.step - start) * dt)))]
        assert row["time_s"] == pytest.approx((a.step - start) * dt, rel=1e-9)
        intruder = a.data[a.data["id"].round() == 1].iloc[0]
        assert intruder["x"] == pytest.approx(row["intruder_x_m"], rel=1e-5)  # dump writes 6 digits
        assert (chains.chain_table(c)["chain"].nunique() if len(c.data) else 0) == row["chains"]
    assert chains.drag_timestep(tmp_path / "d") == dt  # what intruder-figure-chains reads
    pvd = chains.write_series(tmp_path / "vtk", atoms, local, dt)
    assert pvd.read_text().count("<DataSet ") == 2 * len(atoms)
    # the ParaView series' times are series.csv's: counted from the drag's start
    import xml.etree.ElementTree as ET

    times = [
        float(d.get("timestep"))
        for d in ET.parse(pvd).getroot().iter("DataSet")
        if d.get("part") == "0"
    ]
    assert times[0] == 0.0
    for t in times[1:]:
        assert np.min(np.abs(series["time_s"] - t)) < 1e-9


def test_failed_run_is_marked_failed_with_its_error(tmp_path, parametric):
    root = parametric[2]
    meta = run_stage(
        "drag",
        tmp_path / "bad",
        {
            **SMALL_PARAMETRIC,
            "K": 1000,
            "V": 1.0,
            "tmax": 0.01,
            "packing": root / "packing" / "packing.restart",
        },
    )
    assert meta["status"] == "failed"
    assert "exceeds tmax" in meta["error"]
    assert json.loads((tmp_path / "bad" / "meta.json").read_text())["status"] == "failed"


def test_calibration_box_stress_is_near_the_paper_value(tmp_path):
    settle = run_stage("settle", tmp_path / "packing", {**SMALL_CALIBRATION, **packing_seeds(0)})
    assert settle["status"] == "ok", settle.get("error")
    s = settle["summary"]
    # the paper: 0.13 m of grains above the intruder give 2.1 kPa; the side
    # walls carry part of the weight (Janssen), so the measured stress may be
    # below rho phi g h; the bound is 2.1 +- 0.4 kPa
    assert s["vertical_stress_at_intruder_Pa"] == pytest.approx(2100, abs=400)
    # the drag with the wire through the end wall (wire_guide 1, the deck's default for the
    # calibration box): it reaches x_stop without leaving the bed (depth > 0 at every
    # sample), with the deck's guide point at (box_x, y0, z0) = (0.4, 0.1, 0.1). That the
    # force then points at the guide, with the wire's tension, is checked against the closed
    # form in test_fix_virtual_spring (Guide.*); docs/decks.md
    drag = run_stage(
        "drag",
        tmp_path / "drag",
        {**SMALL_CALIBRATION, "packing": tmp_path / "packing" / "packing.restart"},
    )
    assert drag["status"] == "ok", drag.get("error")
    assert drag["summary"]["x_final_m"] >= SMALL_CALIBRATION["x_stop_m"]
    series = pd.read_csv(tmp_path / "drag" / "series.csv")
    assert (series["depth_m"] > 0).all()
    assert "guide (0.4 0.1 0.1)" in (tmp_path / "drag" / "log.liggghts").read_text()
