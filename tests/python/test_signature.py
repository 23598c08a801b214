"""intruder.diagnosis.signature on traces whose features are known by construction: sawtooths
(drop count, sizes and times exact), falls with wiggles, flat tops and equal peaks (the drop
rule's edge cases), sines and white noise (the band shares)."""
import numpy as np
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


def test_sawtooth_drops_are_exactly_the_teeth():
    """100 samples a tooth at 2 kHz (20 Hz), rising from 5 N by 0.1 N a sample to 14.9 N, then
    back to 5 N: every tooth but the last (which never falls) is one drop of 9.9 N from sample
    99 + 100 j to 100 + 100 j."""
    k = np.arange(2000)
    t, f = k / 2000.0, 5.0 + 0.1 * (k % 100)
    drops = signature.find_drops(t, f, 0.5)
    assert drops == [(99 + 100 * j, 100 + 100 * j) for j in range(19)]
    s = signature.signature(t, f)
    assert s["drop_rate_hz"] == pytest.approx(19 / t[-1], rel=1e-12)  # 19 drops in 0.9995 s
    assert s["drop_mean"] == pytest.approx(9.9, rel=1e-12)
    assert s["drop_p90"] == pytest.approx(9.9, rel=1e-12)
    assert s["wait_mean"] == pytest.approx(0.05, rel=1e-9)
    assert s["loading_slope"] == pytest.approx(0.1 * 2000, rel=1e-9)  # 0.1 N a 0.5 ms sample
    assert s["first_peak"] == pytest.approx(14.9, rel=1e-12)
    assert s["first_peak_time"] == pytest.approx(99 / 2000, rel=1e-12)


def test_decaying_peaks_have_a_negative_trend():
    t, f = sawtooth(decay=0.5)
    assert signature.signature(t, f)["peak_trend"] < -0.3


def test_steady_trace_has_no_drops():
    t = np.arange(0, 1, 1e-3)
    s = signature.signature(t, 10 + 0.01 * np.sin(2 * np.pi * 3 * t))
    assert s["drop_rate_hz"] == 0.0 and np.isnan(s["loading_slope"])


def drops(values, drop_min):
    f = np.array(values, float)
    return signature.find_drops(np.arange(len(f)), f, drop_min)


def test_wiggles_smaller_than_drop_min_belong_to_the_fall():
    # 10 -> 6, back up 1 (less than drop_min 2), on down to 3: one drop of 7
    assert drops([0, 10, 6, 7, 3, 8], 2.0) == [(1, 4)]
    # a rebound of exactly drop_min stays inside the fall; more than drop_min ends it
    assert drops([0, 10, 6, 8, 3, 9], 2.0) == [(1, 4)]
    assert drops([0, 10, 6, 8.5, 3, 9], 2.0) == [(1, 2), (3, 4)]


def test_a_fall_of_exactly_drop_min_is_a_drop_and_a_smaller_one_is_not():
    assert drops([0, 10, 8, 12], 2.0) == [(1, 2)]
    assert drops([0, 10, 8.5, 12], 2.0) == []


def test_drops_at_the_ends_of_the_trace():
    # the first sample can be a peak, the last a trough (the trace ends falling)
    assert drops([10, 4, 9, 1], 2.0) == [(0, 1), (2, 3)]
    # a peak reached from the start needs no rise before it (the start is not a base)
    assert drops([9, 10, 2], 2.0) == [(1, 2)]


def test_flat_tops_and_equal_peaks_give_the_later_sample():
    assert drops([0, 10, 10, 10, 2], 2.0) == [(3, 4)]
    # equal peaks with a dip shallower than drop_min between them: one drop, from the later
    assert drops([0, 10, 9, 10, 2], 2.0) == [(3, 4)]
    # ... and two drops when the dip is deep enough; the trough is the first of equal lows
    assert drops([0, 10, 2, 10, 2, 2], 2.0) == [(1, 2), (3, 4)]


def test_a_constant_trace_has_no_drop_even_at_drop_min_zero():
    assert signature.find_drops(np.arange(50.0), np.zeros(50), 0.0) == []
    assert signature.signature(np.arange(50.0), np.zeros(50))["drop_rate_hz"] == 0.0


BANDS = [f"power_{lo}_{hi}" for lo, hi in signature.BANDS_HZ]


@pytest.mark.parametrize(
    "freq, band",
    [
        (3.3, "power_0_10"),
        (25.3, "power_10_50"),
        (71.9, "power_50_100"),
        (121.7, "power_100_200"),
        (333.1, "power_200_500"),
    ],
)
def test_a_sine_has_its_power_in_its_band(freq, band):
    """A sine on a linear ramp (removed by the detrending), 4 s at 1 kHz, not a whole number of
    cycles: the leakage of the rectangular window outside the band is below 1 %."""
    t = np.arange(0, 4, 1e-3)
    s = signature.signature(t, 5 + 20 * t + np.sin(2 * np.pi * freq * t))
    assert s[band] > 0.99
    assert sum(s[b] for b in BANDS) <= 1 + 1e-12


def test_a_band_above_the_nyquist_frequency_is_no_feature():
    """At 300 Hz (Nyquist 150 Hz) the 200-500 Hz band holds no frequency of the trace: NaN, not
    a share of 0 that the model would match by construction; the 100-200 Hz band holds 100-150."""
    t = np.arange(0, 4, 1 / 300)
    s = signature.signature(t, np.sin(2 * np.pi * 121.7 * t))
    assert np.isnan(s["power_200_500"]) and s["power_100_200"] > 0.99


def test_white_noise_shares_are_the_bands_widths():
    """White noise has a flat spectrum: a band's share of the power up to the 500 Hz Nyquist
    frequency is its width / 500 Hz. 60 s at 1 kHz: a band of B Hz holds 60 B periodogram bins,
    each an exponential variable, so its share scatters by 1/sqrt(60 B); allowed: 4 of that."""
    rng = np.random.default_rng(7919)
    t = np.arange(0, 60, 1e-3)
    s = signature.signature(t, rng.normal(0, 1, len(t)))
    for lo, hi in signature.BANDS_HZ:
        expected = (hi - lo) / 500.0
        assert s[f"power_{lo}_{hi}"] == pytest.approx(expected, rel=4 / np.sqrt(60 * (hi - lo)))
