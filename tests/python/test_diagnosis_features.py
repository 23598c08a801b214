"""intruder.diagnosis.features: the signature's statistics of the measuring chain, the positions and
the spin, on traces whose values are known by construction."""
import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import recording as rec
from intruder.diagnosis.features import chain_features, features, position_features
from intruder.diagnosis.recording import Trace, load

from diagnosis_toy import ramped


def sawtooth(k=2000.0, v=1.0, level=100.0, fall=0.5, rate=1000.0, duration=0.8, gain=1.0):
    """T rises at k v to `level`, falls to fall * level at once, again and again."""
    t = np.arange(0, duration, 1 / rate)
    period = level * (1 - fall) / (k * v)
    f = np.where(
        t < level / (k * v), k * v * t, fall * level + k * v * ((t - level / (k * v)) % period)
    )
    return t, gain * f


def test_stick_stiffness_is_the_loading_slope_over_v_and_the_ratio_ignores_a_gain():
    t, f = sawtooth()
    a = features(Trace(t, f), drop_min=5.0, v=1.0)
    assert a["stick_stiffness"] == pytest.approx(2000.0, rel=0.02)
    t, g = sawtooth(gain=1.6)
    b = features(Trace(t, g), drop_min=8.0, v=1.0)
    assert b["stick_stiffness"] == pytest.approx(1.6 * 2000.0, rel=0.02)
    assert b["stiffness_over_level"] == pytest.approx(a["stiffness_over_level"], rel=0.02)
    t, h = sawtooth(k=1000.0)  # a softer chain: same levels, half the slope
    c = features(Trace(t, h), drop_min=5.0, v=1.0)
    assert c["stiffness_over_level"] == pytest.approx(0.5 * a["stiffness_over_level"], rel=0.03)


def test_first_rise_exponent_is_1_for_a_sudden_start_and_2_for_a_uniform_ramp():
    t = np.arange(0, 0.3, 1e-3)
    lin = chain_features(t, 20000.0 * t, [], 1.0)
    assert lin["first_rise_exponent"] == pytest.approx(1.0, abs=0.02)
    assert lin["first_rise_stiffness"] == pytest.approx(20000.0, rel=0.01)
    quad = chain_features(t, 20000.0 * t * t / (2 * 0.4), [], 1.0)  # ramp 0.4 s, t < t_r
    assert quad["first_rise_exponent"] == pytest.approx(2.0, abs=0.02)


def test_k_direct_is_the_chain_stiffness_whatever_the_bed_does():
    rng = np.random.default_rng(3)
    t = np.arange(0, 0.8, 1e-3)
    tether = t.copy()
    intruder = np.cumsum(rng.uniform(0, 2e-3, len(t)))  # an erratic intruder
    intruder = np.minimum(intruder, tether)
    f = 12000.0 * (tether - intruder)
    out = position_features(Trace(t, f, tether, intruder), 1.0)
    assert out["k_direct"] == pytest.approx(12000.0, rel=1e-6)


def test_k_direct_is_not_attenuated_by_the_encoders_noise_and_the_model_gets_each_channels_own(
    tmp_path,
):
    """A drag with T = 20 kN/m x extension exactly, the extension 1.5-3.5 mm (stick-slip
    sawtooth), recorded with a quiet tether encoder (1e-5 m) and a noisy intruder one (3e-4 m).
    The slope of T against the noisy extension is attenuated (errors in the regressor: by
    var(ext) / (var(ext) + var(noise)) = 0.79 here); k_direct, the inverse slope of the extension
    against T, reads 20 kN/m within 6 % (3 sd of the estimator on its 300 points: 2.2 % over 20
    noise draws), from the recording and from the same drag seen as the model sees it (each
    channel with the recording's own noise)."""
    from scipy import stats as sst
    from intruder.diagnosis.chain import LEAD_S, virtual

    rng = np.random.default_rng(20261219)
    ts = np.arange(0, 0.8, 5e-4)
    ext = 2.5e-3 + 1e-3 * (2 * ((ts * 12) % 1.0) - 1)
    tether = 0.1 + ts
    sim = pd.DataFrame(
        {
            "time_s": ts,
            "tension_N": 20000.0 * ext,
            "tether_x_m": tether,
            "intruder_x_m": tether - ext,
        }
    )
    rate = 1000.0
    t = np.arange(0.0, LEAD_S + 0.8, 1.0 / rate)
    quiet = t < LEAD_S  # before the drag: nothing loaded, nothing moving
    seen = lambda c: np.where(
        quiet, sim[c].iloc[0] if c != "tension_N" else 0.0, np.interp(t - LEAD_S, ts, sim[c])
    )
    path = tmp_path / "rec.csv"
    pd.DataFrame(
        {
            "time_s": t,
            "tension_N": seen("tension_N") + rng.normal(0, 0.3, len(t)),
            "tether_x_m": seen("tether_x_m") + rng.normal(0, 1e-5, len(t)),
            "intruder_x_m": seen("intruder_x_m") + rng.normal(0, 3e-4, len(t)),
        }
    ).to_csv(path, index=False)
    r = load(path)
    assert r.position_noise["intruder_x_m"] == pytest.approx(3e-4, rel=0.15)
    assert r.position_noise["tether_x_m"] == pytest.approx(1e-5, rel=0.3)
    tr = r.trace
    forward = sst.theilslopes(tr.f, tr.tether - tr.intruder)[0]
    assert forward < 0.9 * 20000.0  # the attenuated slope the estimator avoids
    assert position_features(tr, 1.0)["k_direct"] == pytest.approx(20000.0, rel=0.06)
    t_end = float(r.t[-1]) - 0.02
    k_model = [
        position_features(virtual(sim, r.rate, r.noise, t_end, s, (), r.position_noise), 1.0)[
            "k_direct"
        ]
        for s in range(5)
    ]
    assert np.median(k_model) == pytest.approx(20000.0, rel=0.06)


@pytest.mark.parametrize("shape", ["uniform", "cosine"])
@pytest.mark.parametrize("t_r", [0.0589, 0.15, 0.283])
def test_the_tethers_lag_from_its_own_onset_is_half_the_ramp_whatever_its_shape(shape, t_r):
    """Both starts are point-symmetric about t_r / 2 in velocity, so once at speed the tether
    is V t_r / 2 behind V (t - t0), exactly. Read through the independent rig's piston encoder
    (2e-5 m noise, 1e-5 m steps, 1 kHz; 20 draws), the onset fitted as x = a (t - t0)^p lies
    within 1.5 ms of t0 (median), and so the lag within 1.5 ms of t_r / 2 for both shapes
    (measured on 200 draws: the cosine's onset 0.4-0.6 ms late, the power law leaning on the
    part past t_r / 4 where the cosine falls below its t^3 start): the estimate does not
    depend on the shape, where the tension-based start does (the cosine's t^3 rise is detected
    later)."""
    from intruder.diagnosis.chain import Trace

    rng = np.random.default_rng(20261223)
    t = np.arange(0.0, 1.0, 1e-3)
    err, lag = [], []
    for _ in range(20):
        t0 = 0.1 + rng.uniform(0, 1e-3)
        x = np.round((ramped(t, t0, t_r, shape) + rng.normal(0, 2e-5, len(t))) / 1e-5) * 1e-5
        onset = rec.motion_onset(t, x)
        err.append(onset - t0)
        keep = t >= 0.12  # a tension-based start anywhere after the onset: the lag does not move
        tr = Trace(
            t[keep] - 0.12,
            np.linspace(0, 50, keep.sum()),
            x[keep] - x[0],
            x[keep] - x[0] - 2e-3,
            onset=onset - 0.12,
        )
        lag.append(position_features(tr, 1.0)["tether_lag"])
    assert abs(np.median(err)) < 1.5e-3
    assert np.median(lag) == pytest.approx(t_r / 2, abs=1.5e-3)


def test_spin_features_average_from_the_first_slip_and_the_recording_takes_the_gyroscope_bias(
    tmp_path,
):
    """The spin features are the mean of omega_y and of |omega_y| from the first slip on: a
    trace that spins at -40 rad/s before its first drop and alternates +60/-20 rad/s after it
    gives 20 and 40 rad/s exactly. A recording's spin channel is zeroed on its idle samples as
    the load cell is: a 0.35 rad/s bias with 0.6 rad/s of noise leaves a mean within 3 sd of
    the mean (0.6 / sqrt(n)) of the true 20 rad/s, the model's drag seen with the recording's
    noise the same, and a drag without the column is refused by name."""
    from intruder.diagnosis.chain import LEAD_S, virtual
    from intruder.diagnosis.features import spin_features

    t = np.arange(0, 0.4, 1e-3)
    w = np.where(np.arange(len(t)) < 100, -40.0, np.where(np.arange(len(t)) % 2, 60.0, -20.0))
    tr = Trace(t, np.ones_like(t), spin=w)
    out = spin_features(tr, [(100, 110), (200, 210)])
    assert out == {"spin_mean": pytest.approx(20.0), "spin_abs_mean": pytest.approx(40.0)}
    assert all(np.isnan(v) for v in spin_features(Trace(t, t), [(1, 2)]).values())
    # a recording: a loading ramp after LEAD_S, spin 20 rad/s once the drag runs
    rng = np.random.default_rng(20261220)
    rate = 1000.0
    tt = np.arange(0.0, LEAD_S + 0.5, 1.0 / rate)
    moving = tt >= LEAD_S
    f = np.where(moving, 2000.0 * (tt - LEAD_S), 0.0) + rng.normal(0, 0.3, len(tt))
    spin = np.where(moving, 20.0, 0.0) + 0.35 + rng.normal(0, 0.6, len(tt))
    path = tmp_path / "rec.csv"
    pd.DataFrame({"time_s": tt, "tension_N": f, "intruder_wy_rad_s": spin}).to_csv(
        path, index=False
    )
    r = load(path)
    assert r.has_spin and not r.has_positions
    assert r.spin_noise == pytest.approx(0.6, rel=0.25)
    late = r.t > 0.01
    assert np.mean(r.trace.spin[late]) == pytest.approx(20.0, abs=3 * 0.6 / np.sqrt(late.sum()))
    ts = np.arange(0, 0.5, 5e-4)
    sim = pd.DataFrame(
        {
            "time_s": ts,
            "tension_N": 2000.0 * ts,
            "tether_x_m": ts,
            "intruder_x_m": ts,
            "intruder_wy_rad_s": np.full_like(ts, 20.0),
        }
    )
    v = virtual(sim, r.rate, r.noise, 0.45, 3, (), None, r.spin_noise)
    late = v.t > 0.01
    assert np.mean(v.spin[late]) == pytest.approx(20.0, abs=3 * 0.6 / np.sqrt(late.sum()))
    with pytest.raises(ValueError, match="intruder_wy_rad_s"):
        virtual(
            sim.drop(columns="intruder_wy_rad_s"), r.rate, r.noise, 0.45, 3, (), None, r.spin_noise
        )


def test_the_drops_fall_rate_is_gain_free_and_capped_by_a_low_pass():
    """A sawtooth whose drops fall within one sample: the steepest fall per newton of drop is the
    sampling rate, whatever the gain. Through a first-order low-pass it falls with the cut-off:
    the filter takes 1 - exp(-2 pi f_c dt) of a step per sample (0.12 at 20 Hz and 1 kHz)."""
    from intruder.diagnosis import effects as fx

    t, f = sawtooth(level=100.0, fall=0.5, rate=1000.0)
    sharp = features(Trace(t, f), drop_min=5.0, v=1.0)["drop_fall_rate"]
    assert sharp == pytest.approx(1000.0, rel=1e-9)
    t, g = sawtooth(level=100.0, fall=0.5, rate=1000.0, gain=1.6)
    assert features(Trace(t, g), drop_min=8.0, v=1.0)["drop_fall_rate"] == pytest.approx(
        sharp, rel=1e-9
    )
    rates = [
        features(Trace(t, fx.lowpass(t, f, fc)), drop_min=5.0, v=1.0)["drop_fall_rate"]
        for fc in (20.0, 50.0, 200.0, 2000.0)
    ]
    assert rates == sorted(rates) and rates[0] < 0.3 * sharp and rates[-1] > 0.95 * sharp
