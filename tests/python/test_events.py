"""intruder.events on synthetic drags whose events are known by construction."""
import math

import numpy as np
import pandas as pd
import pytest

from intruder import events as ev

# a 10 mm grain of 2650 kg/m3 on a 100 kN/m spring, dragged at 0.25 m/s
M = 2650.0 * math.pi / 6 * 0.01**3
K, V = 1.0e5, 0.25
P = 2 * math.pi * math.sqrt(M / K)  # 0.740 ms
SUMMARY = {
    "delta_m": 0.01,
    "x_start_m": 0.02,
    "x_stop_m": 0.18,
    "K_N_per_m": K,
    "V_m_per_s": V,
    "intruder_mass_kg": M,
}


def trace(dt, t_load=0.8e-3, t_slip=0.2e-3, t_end=0.4):
    """Stick-slip of a stiff spring: the intruder held for t_load (T rises K V t_load = 20 N),
    then slipping at the speed that brings T back in t_slip; x from 0.03 m (in the window)."""
    t = np.arange(0.0, t_end, dt)
    cycle = t_load + t_slip
    phase = np.mod(t, cycle)
    v_slip = V * cycle / t_slip
    n = np.floor(t / cycle)
    x = 0.03 + n * V * cycle + np.where(phase < t_load, 0.0, (phase - t_load) * v_slip)
    v = np.where(phase < t_load, 0.0, v_slip)
    tether = 0.03 + 5.0 + V * t  # T = K (tether - x) - K * 5 m + 5 N of preload
    tension = K * (V * t - (x - 0.03)) + 5.0
    return pd.DataFrame(
        {
            "time_s": t,
            "tether_x_m": tether,
            "intruder_x_m": x,
            "intruder_vx_m_s": v,
            "tension_N": tension,
        }
    )


def test_a_0p8_ms_load_up_is_resolved_by_the_fast_series():
    fast = trace(dt=1.9e-5)  # drag.in's fast series at 100 kN/m: every step
    e = ev.drag_events(fast, SUMMARY)
    m = e["measures"]
    assert m["events_resolved"]
    # the window starts at x_start + 2 delta = 0.04 m, 0.01 m = 40 cycles of 0.25 mm after 0.03 m
    cycles = 0.4 / 1.0e-3 - 40
    assert m["stick_count"] == pytest.approx(cycles, abs=2)
    assert m["mean_stick_duration_s"] == pytest.approx(0.8e-3, rel=0.03)
    assert m["stick_fraction"] == pytest.approx(0.8, abs=0.03)
    assert m["stick_slip"]
    # one tension peak per cycle, each dropping the 20 N the stick loaded
    assert m["peak_rate_per_s"] == pytest.approx(1000.0, rel=0.02)
    assert m["mean_peak_drop_N"] == pytest.approx(K * V * 0.8e-3, rel=0.03)


def test_the_same_drag_sampled_every_0p5_ms_is_not_resolved():
    fast = trace(dt=5e-4)  # series.csv's sample_dt: 0.68 of the period
    m = ev.drag_events(fast, SUMMARY)["measures"]
    assert not m["events_resolved"]
    # and what it sees is not the drag's stick-slip: sticks merge across the unresolved slips
    # (measured: 166 sticks of 1.64 ms for the 360 of 0.8 ms)
    assert m["stick_count"] < 0.6 * 360
    assert m["mean_stick_duration_s"] > 1.5 * 0.8e-3


def test_a_free_oscillation_on_the_spring_is_not_stick_slip():
    # x = V t - (V / w) sin w t: the intruder is below 0.1 V for 0.144 P of every period,
    # shorter than the P / 4 a stick must last
    w = 2 * math.pi / P
    t = np.arange(0.0, 0.4, 1.9e-5)
    x = 0.03 + V * t - V / w * np.sin(w * t)
    v = V * (1 - np.cos(w * t))
    fast = pd.DataFrame(
        {
            "time_s": t,
            "intruder_x_m": x,
            "intruder_vx_m_s": v,
            "tension_N": K * V / w * np.sin(w * t),
        }
    )
    runs_ = ev.stuck_runs(fast, V, 0.0)
    assert runs_["duration_s"].median() == pytest.approx(0.144 * P, rel=0.08)
    m = ev.drag_events(fast, SUMMARY)["measures"]
    assert m["stick_count"] == 0 and not m["stick_slip"]


def test_the_load_up_of_a_held_intruder_is_linear_with_slope_k_v():
    # held until T = 40 N (t_c = 40 / (K V) = 1.6 ms), then moving at 2 V
    dt = 1.9e-5
    t = np.arange(0.0, 0.01, dt)
    t_c = 40.0 / (K * V)
    x = 0.03 + np.where(t < t_c, 0.0, 2 * V * (t - t_c))
    v = np.where(t < t_c, 0.0, 2 * V)
    fast = pd.DataFrame(
        {
            "time_s": t,
            "intruder_x_m": x,
            "intruder_vx_m_s": v,
            "tension_N": K * (V * t - (x - 0.03)),
        }
    )
    m = ev.load_up(fast, SUMMARY)
    assert m["critical_time_s"] == pytest.approx(t_c, abs=dt)
    assert m["critical_tension_N"] == pytest.approx(40.0, abs=K * V * dt)
    assert m["rise_r2"] > 0.999
    assert m["rise_slope_ratio"] == pytest.approx(1.0, abs=0.01)
    assert m["rise_curvature"] == pytest.approx(1.0, abs=0.01)


def test_a_steepening_rise_has_a_curvature_above_one():
    # T = a t^2 up to t_c: the second half's slope is 3 times the first's
    dt = 1e-5
    t = np.arange(0.0, 0.004, dt)
    t_c = 0.002
    v = np.where(t < t_c, V * (1 - t / t_c), 2 * V)  # v falls from V: dT/dt = K (V - v) grows
    x = 0.03 + np.concatenate([[0.0], np.cumsum(v[:-1]) * dt])
    fast = pd.DataFrame(
        {
            "time_s": t,
            "intruder_x_m": x,
            "intruder_vx_m_s": v,
            "tension_N": K * (V * t - (x - 0.03)),
        }
    )
    m = ev.load_up(fast, SUMMARY)
    assert m["rise_curvature"] == pytest.approx(3.0, rel=0.05)
    assert m["rise_r2"] < 0.99


def test_series_samples_are_classed_by_the_resolved_sticks():
    sticks = pd.DataFrame(
        {
            "start_s": [0.010, 0.030],
            "end_s": [0.012, 0.031],
            "duration_s": [0.002, 0.0011],
            "x_m": [0.05, 0.06],
            "tension_start_N": [1.0, 1.0],
            "tension_end_N": [2.0, 2.0],
        }
    )
    t = np.array([0.009, 0.0105, 0.012, 0.0305, 0.032])
    # the second stick (1.1 ms) is longer than P / 4 = 0.185 ms as well
    assert ev.stuck_at(t, sticks, P).tolist() == [False, True, True, True, False]
    # a stick shorter than P / 4 does not count
    assert ev.stuck_at(t, sticks, 10 * P).tolist() == [False, True, True, False, False]
