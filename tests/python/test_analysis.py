"""intruder.analysis on synthetic series whose measures are known by construction."""
import numpy as np
import pandas as pd
import pytest

from intruder.paper import analysis

SUMMARY = {"delta_m": 0.01, "x_start_m": 0.02, "x_stop_m": 0.18, "K_N_per_m": 1000.0, "V_m_per_s": 1.0}


def synthetic(stick_pattern):
    """A drag sampled every 1 ms, the intruder moving at 0 (stick) or 2 (slip) m/s."""
    n = len(stick_pattern)
    v = np.where(stick_pattern, 0.0, 2.0)
    x = 0.02 + np.concatenate([[0.0], np.cumsum(v[:-1])]) * 1e-3
    return pd.DataFrame({
        "time_s": np.arange(n) * 1e-3, "intruder_x_m": x, "intruder_vx_m_s": v,
        "tension_N": np.where(stick_pattern, 300.0, 500.0), "f_intr_x_N": -np.linspace(0, 800, n),
        "froude": np.full(n, 2.0), "solid_fraction": np.full(n, 0.6),
        "chains_short": np.where(stick_pattern, 1.0, 4.0),
        "w_bulk_J": np.linspace(0, 9, n), "w_spring_J": np.linspace(0, 10, n),
        "w_bulk_fraction": np.full(n, 0.9), "w_intruder_literal_J": np.linspace(0, -10, n)})


def test_measures_of_a_stick_slip_drag():
    # 10 ms stick, 10 ms slip (2 cm), repeated: x runs 0.02 .. 0.22 m
    pattern = np.tile(np.r_[np.ones(10, bool), np.zeros(10, bool)], 10)
    m = analysis.run_measures(synthetic(pattern), SUMMARY)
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
    assert s["intruder_x_m"].iloc[-1] == pytest.approx(0.178) and s["time_s"].iloc[-1] == pytest.approx(0.079)
    m = analysis.run_measures(s, {**SUMMARY, "drag_time_s": 0.0805, "x_final_m": 0.181})
    assert m["traverse_time_s"] == pytest.approx(0.080)
    # a drag that ended short of x_stop has no traverse time
    m = analysis.run_measures(s, {**SUMMARY, "drag_time_s": 0.0805, "x_final_m": 0.1795})
    assert np.isnan(m["traverse_time_s"])


def test_steady_motion_is_not_stick_slip():
    m = analysis.run_measures(synthetic(np.zeros(100, bool)), SUMMARY)
    assert not m["stick_slip"] and m["stick_count"] == 0 and m["stick_fraction"] == 0.0


def test_aggregate_gives_mean_sd_and_count_per_case():
    rows = pd.DataFrame({"K": [1, 1, 2], "V": [1, 1, 1], "packing": ["p00", "p01", "p00"],
                         "max_tension_N": [1.0, 3.0, 5.0], "stick_slip": [True, False, True]})
    a = analysis.aggregate(rows).set_index(["K", "V"])
    assert a.loc[(1, 1), "max_tension_N"] == 2.0
    assert a.loc[(1, 1), "max_tension_N_sd"] == pytest.approx(np.sqrt(2.0))
    assert a.loc[(1, 1), "n"] == 2 and a.loc[(2, 1), "n"] == 1
    # a measure undefined in one drag: its own count says from how many packings it is
    rows["traverse_time_s"] = [0.5, np.nan, 0.7]
    a = analysis.aggregate(rows).set_index(["K", "V"])
    assert a.loc[(1, 1), "traverse_time_s_n"] == 1 and a.loc[(1, 1), "n"] == 2
    assert a.loc[(1, 1), "stick_slip"] == 0.5
