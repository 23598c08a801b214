"""The own generator's recordings (benchmarks/bench_diagnose.py, make_recording): the position
channels of --positions are the drag's positions behind an encoder zero and its noise, at rest
in the lead-in, and they leave the other columns as they were without them."""
import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import recording as rec
from intruder.diagnosis.recording import load

REPO = Path(__file__).resolve().parents[2]


def bench():
    spec = importlib.util.spec_from_file_location(
        "bench_diagnose", REPO / "benchmarks" / "bench_diagnose.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def drag(v=1.0, duration=0.6, dt=1e-4):
    """A drag's series: the tether at V from t = 0 (the decks' step start), the intruder
    following 5 mm behind once the wire is taut, a sawtooth tension, a spin."""
    t = np.arange(dt, duration, dt)
    tether = 0.15 + v * t
    intruder = 0.15 + np.clip(v * t - 0.005, 0, None)
    tension = 40.0 * np.abs(np.sin(2 * np.pi * 5 * t)) + 100 * np.minimum(t, 0.05)
    return pd.DataFrame(
        {
            "time_s": t,
            "tension_N": tension,
            "tether_x_m": tether,
            "intruder_x_m": intruder,
            "intruder_wy_rad_s": 20 * np.sin(30 * t),
        }
    )


def test_positions_are_the_drags_behind_a_zero_and_noise_and_leave_the_other_columns(tmp_path):
    b = bench()
    s = drag()
    seed = [20261213, 7]
    cond0 = b.make_recording(s, tmp_path / "a.csv", np.random.default_rng(seed), spin=True)
    cond = b.make_recording(
        s, tmp_path / "b.csv", np.random.default_rng(seed), spin=True, positions=True
    )
    a, r = pd.read_csv(tmp_path / "a.csv"), pd.read_csv(tmp_path / "b.csv")
    # the columns of the recording without positions, unchanged
    assert list(r.columns[:3]) == list(a.columns) and (r[a.columns] == a).all().all()
    assert {k: cond[k] for k in cond0} == cond0
    t, lead = r["time_s"].to_numpy(), cond["lead_s"]
    for c in ("tether_x_m", "intruder_x_m"):
        # the drag's own position, at rest at its first value in the lead-in
        want = np.interp(t - lead, np.r_[0.0, s["time_s"]], np.r_[s[c].iloc[0], s[c]])
        noise = r[c].to_numpy() - cond[f"{c}_zero"] - want
        assert abs(noise.mean()) < 4 * b.POSITION_NOISE / np.sqrt(len(t))
        assert noise.std() == pytest.approx(b.POSITION_NOISE, rel=0.1)  # the output's 6 digits
    # the diagnosis reads the tether's onset at the lead-in's end (a step start: within a
    # sample), with a measurement sd of the lag below a sample
    got = load(tmp_path / "b.csv")
    assert got.start + got.onset == pytest.approx(lead, abs=1.0 / cond["rate_hz"])
    assert got.feature_error["tether_lag"] < 1.0 / cond["rate_hz"]
    assert rec.motion_onset(t, r["tether_x_m"].to_numpy()) == pytest.approx(
        lead, abs=1.0 / cond["rate_hz"]
    )
