"""intruder.signature on a sawtooth whose features are known by construction."""
import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import signature


def sawtooth(period=0.05, drop=10.0, base=5.0, duration=1.0, rate=2000.0, decay=0.0):
    """T rises by `drop` over each stick of `period` s, then falls by `drop` at once;
    with `decay` the drops shrink by that fraction per second."""
    t = np.arange(0, duration, 1 / rate)
    phase = (t % period) / period
    f = base + drop * phase * (1 - decay * t)
    return t, f


def test_sawtooth_features():
    t, f = sawtooth()
    s = signature.signature(t, f)
    assert s["drop_rate_hz"] == pytest.approx(20.0, abs=1.0)  # one drop per 50 ms
    assert s["drop_median"] == pytest.approx(10.0, rel=0.02)
    assert s["wait_median"] == pytest.approx(0.05, rel=0.02)
    assert s["loading_slope"] == pytest.approx(10.0 / 0.05, rel=0.02)  # 200 N/s
    assert s["first_peak"] == pytest.approx(15.0, rel=0.01)
    assert s["first_peak_time"] == pytest.approx(0.05, abs=1e-3)
    # sampled peaks jitter by a sample's worth of phase: |trend| < 1 %/s (the decaying case: -50 %/s)
    assert abs(s["peak_trend"]) < 0.01
    assert s["power_10_50"] > 0.5  # the 20 Hz fundamental
    assert s["mean"] == pytest.approx(10.0, rel=0.01)


def test_decaying_peaks_have_a_negative_trend():
    t, f = sawtooth(decay=0.5)
    assert signature.signature(t, f)["peak_trend"] < -0.3


def test_steady_trace_has_no_drops():
    t = np.arange(0, 1, 1e-3)
    s = signature.signature(t, 10 + 0.01 * np.sin(2 * np.pi * 3 * t))
    assert s["drop_rate_hz"] == 0.0 and np.isnan(s["loading_slope"])


def test_zscores_against_an_ensemble():
    ens = pd.DataFrame([signature.signature(*sawtooth(drop=d)) for d in (9.0, 10.0, 11.0)])
    z = signature.zscores(signature.signature(*sawtooth(drop=13.0)), ens)
    assert z["drop_median"] == pytest.approx(3.0, rel=0.05)  # (13 - 10) / 1
