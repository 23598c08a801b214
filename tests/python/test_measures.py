"""intruder.measures: a drag's measures from synthetic series whose measures are known by
construction, and Fig. 5's share of the strong chains' grains ahead of the intruder from
hand-written dumps whose answer is known."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder import measures

SUMMARY = {
    "delta_m": 0.01,
    "x_start_m": 0.02,
    "x_stop_m": 0.18,
    "K_N_per_m": 1000.0,
    "V_m_per_s": 1.0,
}


def synthetic(stick_pattern):
    """A drag sampled every 1 ms, the intruder moving at 0 (stick) or 2 (slip) m/s."""
    n = len(stick_pattern)
    v = np.where(stick_pattern, 0.0, 2.0)
    x = 0.02 + np.concatenate([[0.0], np.cumsum(v[:-1])]) * 1e-3
    return pd.DataFrame(
        {
            "time_s": np.arange(n) * 1e-3,
            "intruder_x_m": x,
            "intruder_vx_m_s": v,
            "tension_N": np.where(stick_pattern, 300.0, 500.0),
            "f_intr_x_N": -np.linspace(0, 800, n),
            "froude": np.full(n, 2.0),
            "solid_fraction": np.full(n, 0.6),
            "chains_short": np.where(stick_pattern, 1.0, 4.0),
            "w_bulk_J": np.linspace(0, 9, n),
            "w_spring_J": np.linspace(0, 10, n),
            "w_bulk_fraction": np.full(n, 0.9),
            "w_intruder_literal_J": np.linspace(0, -10, n),
        }
    )


def test_measures_of_a_stick_slip_drag():
    # 10 ms stick, 10 ms slip (2 cm), repeated: x runs 0.02 .. 0.22 m
    pattern = np.tile(np.r_[np.ones(10, bool), np.zeros(10, bool)], 10)
    m = measures.run_measures(synthetic(pattern), SUMMARY)
    assert m["stick_slip"]
    assert m["mean_stick_duration_s"] == pytest.approx(0.010)
    assert 0.4 < m["stick_fraction"] < 0.6
    assert m["max_tension_N"] == 500.0
    assert m["max_intruder_force_N"] == 800.0
    assert m["mean_froude"] == 2.0
    assert m["short_chains_slip"] == 4.0 and m["short_chains_stick"] == 1.0
    assert m["w_bulk_fraction"] == 0.9
    assert m["w_bulk_fraction_literal"] == pytest.approx(2.0)
    # first sample at or past x_stop = 0.18 m
    x = synthetic(pattern)["intruder_x_m"].to_numpy()
    assert m["traverse_time_s"] == pytest.approx(np.flatnonzero(x >= 0.18)[0] * 1e-3)


def test_an_arrival_between_samples_is_interpolated_to_the_end_of_the_drag():
    # sampled every 1 ms at 2 m/s from x = 0.02 m: the last sample (t = 0.079 s) at 0.178 m;
    # the drag ended at t = 0.0805 s at x = 0.181 m (drag.txt), so x_stop = 0.18 m was
    # reached at 0.079 + 0.002 / 0.003 * 0.0015 = 0.080 s
    s = synthetic(np.zeros(80, bool))
    assert s["intruder_x_m"].iloc[-1] == pytest.approx(0.178) and s["time_s"].iloc[
        -1
    ] == pytest.approx(0.079)
    m = measures.run_measures(s, {**SUMMARY, "drag_time_s": 0.0805, "x_final_m": 0.181})
    assert m["traverse_time_s"] == pytest.approx(0.080)
    # a drag that ended short of x_stop has no traverse time
    m = measures.run_measures(s, {**SUMMARY, "drag_time_s": 0.0805, "x_final_m": 0.1795})
    assert np.isnan(m["traverse_time_s"])


def test_steady_motion_is_not_stick_slip():
    m = measures.run_measures(synthetic(np.zeros(100, bool)), SUMMARY)
    assert not m["stick_slip"] and m["stick_count"] == 0 and m["stick_fraction"] == 0.0


def write_frames(folder: Path, frames):
    """frames: [(step, {id: x}, [(chain, id_from, id_to, force)])] in a periodic 0.2 m box."""
    atoms, chains = [], []
    for step, xs, contacts in frames:
        atoms += [
            "ITEM: TIMESTEP",
            str(step),
            "ITEM: NUMBER OF ATOMS",
            str(len(xs)),
            "ITEM: BOX BOUNDS pp pp ff",
            "0 0.2",
            "0 0.2",
            "0 0.6",
            "ITEM: ATOMS id x y z radius",
        ]
        atoms += [f"{i} {x} 0.1 0.1 0.005" for i, x in xs.items()]
        chains += [
            "ITEM: TIMESTEP",
            str(step),
            "ITEM: NUMBER OF ENTRIES",
            str(len(contacts)),
            "ITEM: BOX BOUNDS pp pp ff",
            "0 0.2",
            "0 0.2",
            "0 0.6",
            "ITEM: ENTRIES c_ch[1] c_ch[2] c_ch[3] c_ch[4] c_ch[5]",
        ]
        chains += [f"{c} {a} {b} {f} {f}" for c, a, b, f in contacts]
    (folder / "atoms.dump").write_text("\n".join(atoms) + "\n")
    (folder / "chains.dump").write_text("\n".join(chains) + "\n")


def test_front_share_at_rest_and_moving(tmp_path):
    # at rest: grains 2, 3 ahead of the intruder (x = 0.05), 4, 5 behind: half in front.
    # moving (the intruder at 0.07, then 0.19: more than one diameter on): 3 of 4 ahead; then,
    # across the periodic boundary (L = 0.2 m), 0.195, 0.005 and 0.01 are ahead of 0.19
    # (by 0.005, 0.015, 0.02) and 0.18 behind: 3 of 4 again
    write_frames(
        tmp_path,
        [
            (
                0,
                {1: 0.05, 2: 0.06, 3: 0.07, 4: 0.04, 5: 0.03},
                [(0, 1, 2, 10.0), (0, 2, 3, 8.0), (1, 1, 4, 5.0), (1, 4, 5, 4.0)],
            ),
            (
                100,
                {1: 0.07, 2: 0.08, 3: 0.09, 4: 0.10, 5: 0.06},
                [(0, 1, 2, 30.0), (0, 2, 3, 20.0), (0, 3, 4, 9.0), (1, 1, 5, 3.0)],
            ),
            (
                200,
                {1: 0.19, 2: 0.195, 3: 0.005, 4: 0.01, 5: 0.18},
                [(0, 1, 2, 50.0), (0, 2, 3, 40.0), (0, 3, 4, 30.0), (1, 1, 5, 1.0)],
            ),
        ],
    )
    t = measures.frame_table(tmp_path / "atoms.dump", tmp_path / "chains.dump")
    assert t["front_share"].tolist() == pytest.approx([0.5, 0.75, 0.75])
    assert t["chains"].tolist() == [2, 2, 2]
    m = measures.frame_measures(t, delta=0.01, x_stop=0.5)
    assert m["front_share_rest"] == pytest.approx(0.5)
    assert m["front_share_moving"] == pytest.approx(0.75)
    assert m["max_chain_force_N"] == pytest.approx(50.0)
    assert m["moving_frames"] == 2
    # the rest frames of drag.in (atoms_rest.dump, chains_rest.dump) take the rest measure
    rest = tmp_path / "rest"
    rest.mkdir()
    write_frames(
        rest,
        [
            (
                0,
                {1: 0.05, 2: 0.06, 3: 0.07, 4: 0.08},
                [(0, 1, 2, 60.0), (0, 2, 3, 5.0), (0, 3, 4, 5.0)],
            )
        ],
    )
    for name in ("atoms", "chains"):
        (tmp_path / f"{name}_rest.dump").write_text((rest / f"{name}.dump").read_text())
    m = measures.dump_measures(tmp_path, {"delta_m": 0.01, "x_stop_m": 0.5})
    assert m["front_share_rest"] == 1.0 and m["max_chain_force_N"] == 60.0
