"""The noise levels the diagnosis takes from a recording: the median absolute deviation about
the median, scaled to the standard deviation of Gaussian noise (1 / Phi^-1(3/4) = 1.4826...),
through scipy.stats.median_abs_deviation(scale="normal")."""
import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from intruder.diagnosis.recording import RecordingError, detect_start, load

NORMAL_SCALE = 1.0 / norm.ppf(0.75)  # 1.482602218505602


def old_formula(x, constant=1.4826):
    """What the code computed by hand before: constant * median(|x - median(x)|)."""
    return constant * float(np.median(np.abs(x - np.median(x))))


@pytest.fixture(scope="module")
def long_quiet_recording(tmp_path_factory):
    """200 000 samples of Gaussian noise before the drag (tension sd 0.3 N about a 1.3 N zero,
    tether sd 2e-4 m, intruder sd 5e-4 m), then a rise at 400 N/s to 20 N."""
    rate, lead, n = 10_000.0, 20.0, 200_000
    rng = np.random.default_rng(20261215)
    t = np.arange(n + 5000) / rate
    f = 1.3 + np.clip((t - lead) * 400.0, 0, 20.0) + rng.normal(0, 0.3, len(t))
    tether = 0.01 + np.clip(t - lead, 0, None) * 0.02 + rng.normal(0, 2e-4, len(t))
    intruder = 0.05 + rng.normal(0, 5e-4, len(t))
    path = tmp_path_factory.mktemp("noise") / "rec.csv"
    pd.DataFrame(
        {"time_s": t, "tension_N": f, "tether_x_m": tether, "intruder_x_m": intruder}
    ).to_csv(path, index=False, float_format="%.10g")
    return path


def test_the_noise_of_a_recording_is_the_gaussian_sd(long_quiet_recording):
    r = load(long_quiet_recording)
    before = (pd.read_csv(long_quiet_recording)["time_s"] < r.start).sum()
    assert before >= 199_000  # the start is found at the end of the 20 s of noise
    assert r.noise == pytest.approx(0.3, rel=0.01)
    # each encoder's own noise
    assert r.position_noise["intruder_x_m"] == pytest.approx(5e-4, rel=0.01)
    assert r.position_noise["tether_x_m"] == pytest.approx(2e-4, rel=0.01)


def test_the_noise_is_the_old_hand_written_estimate(long_quiet_recording):
    r = load(long_quiet_recording)
    df = pd.read_csv(long_quiet_recording)
    before = df["time_s"].to_numpy() < r.start
    f = df["tension_N"].to_numpy()[before]
    x = df["intruder_x_m"].to_numpy()[before]
    # the same quantity: exactly with the exact constant, and to the 1.5e-6 relative by
    # which the old code's truncated constant 1.4826 differs from 1 / Phi^-1(3/4)
    assert r.noise == pytest.approx(old_formula(f, NORMAL_SCALE), rel=1e-12)
    assert r.position_noise["intruder_x_m"] == pytest.approx(
        old_formula(x, NORMAL_SCALE), rel=1e-12
    )
    assert r.noise == pytest.approx(old_formula(f), rel=2e-6)
    assert abs(NORMAL_SCALE / 1.4826 - 1) == pytest.approx(1.4958e-6, rel=1e-3)


@pytest.mark.parametrize("factor, found", [(1.001, True), (0.999, False)])
def test_the_start_threshold_is_six_normal_scaled_mads(factor, found):
    """The first 0.02 s hold -a (10x), 0 and +a (10x): median 0, MAD a, sigma 1.4826 a. A step
    to just above 6 sigma is a drag, one to just below is not."""
    a = 0.05
    rate = 1000.0
    quiet = np.array([-a] * 10 + [0.0] + [a] * 10)
    np.random.default_rng(3).shuffle(quiet)
    level = factor * 6 * NORMAL_SCALE * a
    f = np.concatenate([quiet, np.full(100, level)])
    t = np.arange(len(f)) / rate
    if found:
        assert detect_start(t, f) == pytest.approx(len(quiet) / rate, abs=2 / rate)
    else:
        with pytest.raises(RecordingError, match="no drag found"):
            detect_start(t, f)
