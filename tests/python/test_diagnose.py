"""The diagnosis's stages on their own, and the whole pipeline on a toy simulator whose
answers are known (a spring-block stick-slip: exact chain and ramp effects, a bimodal bed)."""
import math
import subprocess
import sys
from pathlib import Path


import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import effects as fx
from intruder.diagnosis import fit, gate, stats
from intruder.diagnosis import recording as rec
from intruder.diagnosis.chain import Recording, Trace, as_recorded
from intruder.diagnosis.features import chain_features, features, position_features

# the console script of the installed package (pyproject.toml), next to the interpreter
DIAGNOSE = [str(Path(sys.executable).parent / "intruder-diagnose")]


# ------------------------------------------------------------------ effects and features

def test_lowpass_is_exact_for_a_step_and_a_ramp():
    fc = 20.0
    t = np.linspace(0, 0.2, 401)
    y = fx.lowpass(t, np.ones_like(t), fc)
    assert np.allclose(y, 1.0)  # a constant passes unchanged
    tau = 1 / (2 * np.pi * fc)
    y = fx.lowpass(t, t.copy(), fc)
    # a ramp started at rest at t = 0 with y(0) = 0: y = t - tau (1 - exp(-t / tau))
    assert np.allclose(y, t - tau * (1 - np.exp(-t / tau)), atol=1e-12)


def sawtooth(k=2000.0, v=1.0, level=100.0, fall=0.5, rate=1000.0, duration=0.8, gain=1.0):
    """T rises at k v to `level`, falls to fall * level at once, again and again."""
    t = np.arange(0, duration, 1 / rate)
    period = level * (1 - fall) / (k * v)
    f = np.where(t < level / (k * v), k * v * t,
                 fall * level + k * v * ((t - level / (k * v)) % period))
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


def test_k_direct_is_not_attenuated_by_the_encoders_noise_and_the_model_gets_each_channels_own(tmp_path):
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
    sim = pd.DataFrame({"time_s": ts, "tension_N": 20000.0 * ext, "tether_x_m": tether,
                        "intruder_x_m": tether - ext})
    rate = 1000.0
    t = np.arange(0.0, LEAD_S + 0.8, 1.0 / rate)
    quiet = t < LEAD_S  # before the drag: nothing loaded, nothing moving
    seen = lambda c: np.where(quiet, sim[c].iloc[0] if c != "tension_N" else 0.0,
                              np.interp(t - LEAD_S, ts, sim[c]))
    path = tmp_path / "rec.csv"
    pd.DataFrame({"time_s": t, "tension_N": seen("tension_N") + rng.normal(0, 0.3, len(t)),
                  "tether_x_m": seen("tether_x_m") + rng.normal(0, 1e-5, len(t)),
                  "intruder_x_m": seen("intruder_x_m") + rng.normal(0, 3e-4, len(t))}).to_csv(path, index=False)
    r = Recording(path)
    assert r.position_noise["intruder_x_m"] == pytest.approx(3e-4, rel=0.15)
    assert r.position_noise["tether_x_m"] == pytest.approx(1e-5, rel=0.3)
    tr = r.trace
    forward = sst.theilslopes(tr.f, tr.tether - tr.intruder)[0]
    assert forward < 0.9 * 20000.0  # the attenuated slope the estimator avoids
    assert position_features(tr, 1.0)["k_direct"] == pytest.approx(20000.0, rel=0.06)
    t_end = float(r.t[-1]) - 0.02
    k_model = [position_features(virtual(sim, r.rate, r.noise, t_end, s, (), r.position_noise), 1.0)["k_direct"]
               for s in range(5)]
    assert np.median(k_model) == pytest.approx(20000.0, rel=0.06)


def _ramped(t, t0, t_r, shape, v=1.0):
    """The tether's travel after a start at t0: a step (t_r = 0), a uniform acceleration or a
    velocity rising as (1 - cos(pi t / t_r)) / 2, all at speed v after t_r."""
    u = np.clip(t - t0, 0.0, None)
    if t_r == 0:
        return v * u
    if shape == "uniform":
        return np.where(u < t_r, v * u * u / (2 * t_r), v * (u - t_r / 2))
    tc = np.minimum(u, t_r)
    return 0.5 * v * (tc - t_r / math.pi * np.sin(math.pi * tc / t_r)) + v * (u - tc)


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
        x = np.round((_ramped(t, t0, t_r, shape) + rng.normal(0, 2e-5, len(t))) / 1e-5) * 1e-5
        onset = rec.motion_onset(t, x)
        err.append(onset - t0)
        keep = t >= 0.12  # a tension-based start anywhere after the onset: the lag does not move
        tr = Trace(t[keep] - 0.12, np.linspace(0, 50, keep.sum()), x[keep] - x[0], x[keep] - x[0] - 2e-3,
                   onset=onset - 0.12)
        lag.append(position_features(tr, 1.0)["tether_lag"])
    assert abs(np.median(err)) < 1.5e-3
    assert np.median(lag) == pytest.approx(t_r / 2, abs=1.5e-3)


def test_the_onset_of_a_step_start_is_the_start_and_a_quantised_quiet_encoder_is_not_a_start():
    """A step in velocity: the onset within 0.1 ms. An encoder that reads one value on more
    than half of its quiet samples (MAD 0) takes its sd for the noise, so a noise excursion
    is not taken for the start (it had put a cosine start 59 ms early)."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 0.6, 1e-3)
    x = _ramped(t, 0.1003, 0.0, "uniform") + rng.normal(0, 2e-6, len(t))
    assert rec.motion_onset(t, x) == pytest.approx(0.1003, abs=1e-4)
    x = np.zeros_like(t)
    x[[3, 9, 14, 40, 41, 42, 43, 44, 45, 46, 47]] = 1e-5  # one step of noise; a burst at 40 ms
    x += _ramped(t, 0.1, 0.15, "cosine")
    assert np.median(np.abs(x[t <= 0.02] - np.median(x[t <= 0.02]))) == 0
    assert rec.motion_onset(t, x) == pytest.approx(0.1, abs=5e-3)
    with pytest.raises(rec.RecordingError, match="never moves"):
        rec.motion_onset(t, np.zeros_like(t))


@pytest.mark.parametrize("shape,t_r", [("cosine", 0.283), ("cosine", 0.0589), ("uniform", 0.283)])
def test_the_onsets_bootstrap_sd_is_its_scatter_over_repeated_recordings(shape, t_r):
    """The parametric bootstrap of one recording's onset (rec.onset_sd) against the onset's
    actual scatter over 100 recordings of the same start through the rig's piston encoder
    (2e-5 m noise, 1e-5 m steps, 1 kHz): the median over 10 recordings within 30 % of it
    (measured on 200 draws: 2.54 against 2.63 ms for the cosine of 0.283 s, 1.04 against 1.18
    for 0.0589 s, 0.76 against 0.90 for the uniform start). A gentle start is uncertain by
    a few ms; a step start is read within a fraction of a sample."""
    rng = np.random.default_rng(20261224)
    t = np.arange(0.0, 1.0, 1e-3)

    def one():
        t0 = 0.1 + rng.uniform(0, 1e-3)
        return t0, np.round((_ramped(t, t0, t_r, shape) + rng.normal(0, 2e-5, len(t))) / 1e-5) * 1e-5
    scatter = np.std([rec.motion_onset(t, x) - t0 for t0, x in (one() for _ in range(100))], ddof=1)
    boot = np.median([rec.onset_sd(t, one()[1]) for _ in range(10)])
    assert 0.7 < boot / scatter < 1.3
    assert boot > 0.5e-3  # the few ms the model's uniform step-like starts do not have
    assert rec.onset_sd(t, one()[1] * 0 + _ramped(t, 0.1, 0.0, "uniform")
                        + rng.normal(0, 2e-5, len(t))) < 0.3e-3


def test_a_tether_channel_that_never_moves_is_refused_only_when_the_positions_are_used(tmp_path):
    path = write_recording(tmp_path / "rec.csv", toy_drag(503), positions=True)
    df = pd.read_csv(path)
    df["tether_x_m"] = 0.1
    df.to_csv(path, index=False)
    r = Recording(path)
    assert "tether" in r.onset_error and "--no-positions" in r.onset_error
    with pytest.raises(rec.RecordingError, match="never moves"):
        dg.Diagnosis(r, ToySimulator(), seeds=12, max_seeds=12, log=lambda *a: None)
    d = dg.Diagnosis(r, ToySimulator(), seeds=12, max_seeds=12, log=lambda *a: None, use_positions=False)
    assert not d.positions


def test_spin_features_average_from_the_first_slip_and_the_recording_takes_the_gyroscope_bias(tmp_path):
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
    pd.DataFrame({"time_s": tt, "tension_N": f, "intruder_wy_rad_s": spin}).to_csv(path, index=False)
    r = Recording(path)
    assert r.has_spin and not r.has_positions
    assert r.spin_noise == pytest.approx(0.6, rel=0.25)
    late = r.t > 0.01
    assert np.mean(r.trace.spin[late]) == pytest.approx(20.0, abs=3 * 0.6 / np.sqrt(late.sum()))
    ts = np.arange(0, 0.5, 5e-4)
    sim = pd.DataFrame({"time_s": ts, "tension_N": 2000.0 * ts, "tether_x_m": ts, "intruder_x_m": ts,
                        "intruder_wy_rad_s": np.full_like(ts, 20.0)})
    v = virtual(sim, r.rate, r.noise, 0.45, 3, (), None, r.spin_noise)
    late = v.t > 0.01
    assert np.mean(v.spin[late]) == pytest.approx(20.0, abs=3 * 0.6 / np.sqrt(late.sum()))
    with pytest.raises(ValueError, match="intruder_wy_rad_s"):
        virtual(sim.drop(columns="intruder_wy_rad_s"), r.rate, r.noise, 0.45, 3, (), None, r.spin_noise)


def test_the_packings_key_ignores_the_drag_deck_and_nothing_else(tmp_path):
    """A change of drag.in gives the drags a new key and keeps the packings'; a change of any
    other deck (settle.in, material.in) or a new deck gives both new keys. settle.in, and every
    deck it includes, never reads drag.in (so it can stay out of the packings' key)."""
    import re
    import shutil
    from intruder import runs
    from intruder.diagnosis.simulator import DRAG_ONLY_DECKS, model_hash
    src = runs.find_inputs()
    inputs = tmp_path / "inputs"
    shutil.copytree(src, inputs)
    driver = tmp_path / "driver"
    driver.write_text("binary")
    keys = lambda: (model_hash(inputs, driver), model_hash(inputs, driver, "settle"))
    drag0, settle0 = keys()
    (inputs / "drag.in").write_text((inputs / "drag.in").read_text() + "# a new column\n")
    drag1, settle1 = keys()
    assert drag1 != drag0 and settle1 == settle0
    for name in ("settle.in", "material.in", "new.in"):
        f = inputs / name
        f.write_text((f.read_text() if f.exists() else "") + "# changed\n")
        drag2, settle2 = keys()
        assert drag2 != drag1 and settle2 != settle1, name
        drag1, settle1 = drag2, settle2
    with pytest.raises(ValueError, match="stage"):
        model_hash(inputs, driver, "pour")
    # what settle.in reads: itself and its includes (${setup} stands for either setup)
    seen, todo = set(), ["settle.in"]
    while todo:
        name = todo.pop()
        seen.add(name)
        text = (src / name).read_text()
        for inc in re.findall(r"^\s*include\s+\$\{inputs\}/(\S+)", text, re.M):
            for setup in ("calibration", "parametric"):
                n = inc.replace("${setup}", setup)
                if n not in seen:
                    todo.append(n)
    assert len(seen) >= 5
    for name in seen:  # no command names it (comments may)
        code = [ln.split("#", 1)[0] for ln in (src / name).read_text().splitlines()]
        assert not any(d in ln for ln in code for d in DRAG_ONLY_DECKS), name


# ----------------------------------------------------------------------------- null model

def mixture(rng, n, F, minority=0.3, jump=4.0):
    """Features of n drags: Gaussian, except that a minority of packings (the intruder
    surfaced) shifts the last third of the features by `jump` sd together."""
    X = rng.normal(size=(n, F))
    group = rng.random(n) < minority
    X[group, -F // 3:] += jump
    return X


@pytest.mark.slow
@pytest.mark.parametrize("minority", [0.0, 0.3])
def test_null_recordings_are_called_mismatched_at_most_at_the_stated_rate(minority):
    rng = np.random.default_rng(11)
    F, trials, false = 30, 300, 0
    for _ in range(trials):
        X = mixture(rng, 13, F, minority)
        members, record = X[:12], X[12]
        dirs = {"a": rng.normal(size=F), "b": np.r_[np.zeros(F - F // 3), np.ones(F // 3)]}
        false += stats.mismatch_test(record, members, np.zeros(F), dirs)["verdict"] == "mismatch"
    assert false / trials <= stats.ALPHA + 0.03


def _sequential_call(rng, record_row, draw, F, dirs, start=12, step=4, budget=20):
    """The diagnosis's loop (diagnose.Diagnosis._test): add `step` members while the call is
    borderline, up to `budget`, then decide by the lean."""
    members = draw(start)
    while True:
        res = stats.mismatch_test(record_row, members, np.zeros(F), dirs)
        if res["verdict"] != "borderline":
            return res["verdict"], len(members)
        if len(members) >= budget:
            return res["lean"], len(members)
        members = np.vstack([members, draw(step)])


@pytest.mark.slow
def test_the_sequential_call_keeps_the_stated_false_alarm_rate_and_its_band_is_symmetric():
    """Null recordings (exchangeable with the members, a 30 % surfaced minority): adding
    packings while p lies within a factor 4 of alpha, on either side, keeps the false-alarm
    rate of the whole sequential procedure within alpha + 0.03; and the band holds on both
    sides: every call made on 12 members with p in [alpha/4, alpha) was deferred."""
    rng = np.random.default_rng(23)
    F, trials, false, deferred_low, low = 30, 300, 0, 0, 0
    dirs = {"a": rng.normal(size=F), "b": np.r_[np.zeros(F - F // 3), np.ones(F // 3)]}
    for _ in range(trials):
        record = mixture(rng, 1, F, 0.3)[0]
        first = stats.mismatch_test(record, mixture(np.random.default_rng(rng.integers(1 << 30)), 12, F, 0.3),
                                    np.zeros(F), dirs)
        if stats.ALPHA / stats.BORDERLINE <= first["p"] < stats.ALPHA:
            low += 1
            deferred_low += first["verdict"] == "borderline" and first["lean"] == "mismatch"
        verdict, _ = _sequential_call(rng, record, lambda m: mixture(rng, m, F, 0.3), F, dirs)
        false += verdict == "mismatch"
    assert false / trials <= stats.ALPHA + 0.03
    assert deferred_low == low


def test_a_call_just_under_alpha_is_deferred_and_a_clear_one_is_not():
    """p between alpha/4 and alpha: borderline, leaning to a mismatch; p below alpha/4: a
    mismatch at once; the lean decides once the budget is spent."""
    rng = np.random.default_rng(8)
    F = 30
    X = rng.normal(size=(12, F))
    seen = set()
    for shift in np.linspace(3.0, 9.0, 61):
        record = rng.normal(size=F) * 0.1
        record[7] += shift
        res = stats.mismatch_test(record, X, np.zeros(F), {})
        p = res["p"]
        if p < stats.ALPHA / stats.BORDERLINE:
            assert res["verdict"] == "mismatch"
            seen.add("clear")
        elif p < stats.ALPHA:
            assert res["verdict"] == "borderline" and res["lean"] == "mismatch"
            seen.add("low")
    assert seen == {"clear", "low"}  # the scan crossed both bands


def test_one_outlying_member_does_not_hide_a_shift_in_another_feature():
    rng = np.random.default_rng(8)
    F = 30
    X = rng.normal(size=(12, F))
    X[0, 3] += 15.0  # one packing far off in feature 3 (e.g. it surfaced at once)
    record = rng.normal(size=F)
    record[7] += 8.0  # the recording off in feature 7, which no member is
    res = stats.mismatch_test(record, X, np.zeros(F), {})
    assert res["verdict"] == "mismatch" and res["tests"]["feature"]["index"] == 7
    like_member = rng.normal(size=F)
    like_member[3] += 15.0  # as far off as that member, in its feature: not a mismatch
    assert stats.mismatch_test(like_member, X, np.zeros(F), {})["verdict"] != "mismatch"


def test_a_recording_of_the_minority_group_is_not_a_mismatch_but_a_shift_is():
    rng = np.random.default_rng(5)
    F = 30
    X = mixture(rng, 12, F, minority=0.0)
    X[:3, -F // 3:] += 4.0  # 3 of 12 members surfaced
    minority = rng.normal(size=F)
    minority[-F // 3:] += 4.0
    assert stats.mismatch_test(minority, X, np.zeros(F), {})["verdict"] != "mismatch"
    shifted = rng.normal(size=F)
    shifted[:5] += 12.0  # an effect in the loading features, far beyond any member
    assert stats.mismatch_test(shifted, X, np.zeros(F), {})["verdict"] == "mismatch"


def test_directional_test_sees_a_coherent_shift_no_single_feature_shows():
    rng = np.random.default_rng(2)
    F = 30
    X = rng.normal(size=(16, F))
    d = np.ones(F)
    record = rng.normal(size=F) + 1.6 * d  # 1.6 sd each: below any per-feature bar
    res = stats.mismatch_test(record, X, np.zeros(F), {"level": d})
    assert res["tests"]["feature"]["p_bonferroni"] > 0.05
    assert res["verdict"] == "mismatch" and res["deciding"] == "direction"


def test_paired_improvement_and_the_gate():
    rng = np.random.default_rng(4)
    F = 20
    r = np.zeros(F)
    sd = np.ones(F)
    before = rng.normal(3.0, 1.0, size=(4, F))  # far from the recording
    after = rng.normal(0.0, 1.0, size=(4, F))   # the effect brings the model to it
    similar = after + rng.normal(0, 0.1, size=after.shape)
    X = rng.normal(size=(12, F))
    loo = stats.loo_z(X, np.zeros(F))
    g = gate.judge(r, sd, before, after, None, loo)
    assert g["improvement"]["significant"] and g["residual"]["within"] and g["passed"]
    # a runner-up that fits as well: no margin, not named
    g2 = gate.judge(r, sd, before, after, similar, loo)
    assert not g2["margin"]["passed"] and not g2["passed"]
    assert gate.outcome(g2, None) == "unidentified"
    # an improvement that leaves a residual far outside the null: pairs are needed
    half = rng.normal(2.2, 1.0, size=(4, F))  # d falls by ~half: significant at the look level
    g3 = gate.judge(r, sd, before, half, None, loo)
    assert g3["improvement"]["significant"] and not g3["residual"]["within"] and gate.needs_pair(g3)


def test_the_gates_residual_is_judged_at_alpha_whatever_the_looks_level():
    """The residual condition spends no level (the improvement and the margin are tested at
    each look's 0.028 so that two looks claim no more than 0.05): a recording whose residual
    against the effect's held-out drags has p between 0.028 and 0.05 lies outside the null
    spread, in the gate as in the variant veto (judged at 0.028 since c3d9986 it had passed the
    gate while the veto, at 0.05, had it outside)."""
    rng = np.random.default_rng(11)
    F = 20
    X = rng.normal(size=(12, F))
    loo = stats.loo_z(X, np.zeros(F))
    sd = np.ones(F)
    after = rng.normal(0.0, 1.0, size=(4, F))
    before = after + 3.0
    found = None
    for shift in np.linspace(2.0, 6.0, 401):  # the recording moved off on one feature
        r = after.mean(axis=0).copy()
        r[0] += shift
        p = stats.residual_within_null(r, after, sd, loo)["p_bonferroni"]
        if gate.LOOK_ALPHA < p < stats.ALPHA:
            found = r
            break
    assert found is not None
    g = gate.judge(found, sd, before, after, None, loo)
    assert g["improvement"]["significant"]
    assert not g["residual"]["within"] and not g["passed"] and gate.needs_pair(g)
    assert g["residual"]["p_bonferroni"] == pytest.approx(p)


def test_the_gate_weighs_a_heavy_tailed_feature_by_its_null_spread():
    """The gate's distance is in the units of the mismatch test: sd times the feature's
    inflation in the baseline's LOO sample. A feature whose null is heavy-tailed (one of twelve
    members far out) is inflated, and one held-out packing far out on it no longer decides the
    improvement; a well-behaved feature keeps the unit sd."""
    rng = np.random.default_rng(7)
    F = 10
    X = rng.normal(size=(12, F))
    X[0, 0] += 20.0  # feature 0: heavy-tailed, one member of the null far out
    loo = stats.loo_z(X, np.zeros(F))
    s = stats.inflation(loo)
    assert s[0] > 2.0 and np.all(s[1:] < 1.6)
    u = gate.units(np.ones(F), loo)
    assert u == pytest.approx(s)
    r = np.zeros(F)
    r[1:4] = 4.0  # the recording is off on features 1-3
    before = np.zeros((4, F))
    after = np.zeros((4, F))
    after[:, 1:4] = 4.0  # the effect moves the model onto the recording there
    after[1, 0] = 4.0 * s[0]  # but one packing of it lies far out on feature 0
    g = gate.judge(r, np.ones(F), before, after, None, loo)
    # d in units: before 3 * 16 / s^2 over features 1-3; after 16 on the one packing, 0 elsewhere
    want_before = np.sum((4.0 / s[1:4]) ** 2)
    assert g["d_before"] == pytest.approx([want_before] * 4)
    assert g["d_after"][1] == pytest.approx(16.0)
    # on that packing the effect still fits better than the baseline (16 < ~43) ...
    assert g["d_after"][1] < g["d_before"][1]
    # ... where with the plain sd the one feature would make it fit worse (16 s^2 ~ 530)
    plain = gate.distances(r, after, np.ones(F))[1]
    assert plain == pytest.approx(16.0 * s[0] ** 2)
    assert plain > gate.distances(r, before, np.ones(F))[1]


def test_the_margin_must_be_a_consistent_lead_over_the_runner_up():
    """The held-out packings choose the candidate and measure its lead, so the lead is tested:
    its paired t on log(d_runner / d_candidate) above the look's critical value. Distances
    built (one feature) to give per-packing ratios d_runner / d_candidate."""
    r, sd = np.zeros(1), np.ones(1)
    before, after = np.full((4, 1), 10.0), np.ones((4, 1))  # d_before 100, d_after 1
    loo = stats.loo_z(np.random.default_rng(5).normal(size=(12, 1)), np.zeros(1))

    def margin(ratios):
        runner = np.sqrt(np.asarray(ratios, float))[:, None]  # d_runner = ratio
        return gate.judge(r, sd, before, after, runner, loo)["margin"]
    # the own generator's subtle rolling resistance named pulley friction: 1.84, 3.10, 0.83,
    # 1.98 on the four packings; the recording lies beyond the candidate on the axis (position
    # 8.6, by hand: (1.3588^2 - 1) / (0.35883^2 - 0.12146 / 4)), the lead is not consistent
    m = margin([1.84, 3.10, 0.83, 1.98])
    assert m["ratio"] == pytest.approx(1.75, abs=0.01) and not m["significant"] and not m["passed"]
    assert m["position"] == pytest.approx(8.60, abs=0.02)
    assert m["d_runner"] == pytest.approx([1.84, 3.10, 0.83, 1.98])  # per packing, in diagnosis.json
    assert m["t"] == pytest.approx(2.05, abs=0.02) and m["critical"] == pytest.approx(3.04, abs=0.01)
    # the rig's subtle chain compliance with positions: a lead on every packing
    m = margin([2.54, 2.09, 2.60, 6.34])
    assert m["significant"] and m["passed"] and m["t"] == pytest.approx(4.5, abs=0.1)
    # a borderline record keeps going to the second look when the lead is only inconsistent
    rec = {"passed": False, "improvement": {"mean_log_ratio": 1.0, "significant": True},
           "margin": margin([1.84, 3.10, 0.83, 1.98]), "residual": {"within": True, "p_bonferroni": 1.0}}
    assert gate.borderline(rec)


def test_the_margin_is_the_recordings_place_between_the_two_whatever_neither_explains():
    """The margin is the recording's position on the axis from the runner-up's held-out mean
    (-1) to the candidate's (+1). Two candidates that differ on features 0-2 only, on four
    packings with paired scatter: a recording at the candidate is at +1, at the runner-up -1,
    midway 0, exactly without scatter. A recording that is also far off on features 3-19,
    which neither candidate moves (a rig unlike the model in ways no effect names), keeps its
    position, while the ratio of the two distances falls from 16 to ~1.1, under the
    1.5 the gate asked before; the gate names it. Two candidates that do not differ are not
    told apart (the separation's estimate <= 0: position NaN, no margin)."""
    F, h = 20, 4
    A = np.zeros(F)
    B = np.zeros(F)
    B[:3] = 2.0
    u = np.ones(F)
    a, b = np.tile(A, (h, 1)), np.tile(B, (h, 1))
    assert gate.separation(a, b, u) == pytest.approx(12.0)
    for r, want in ((A, 1.0), (B, -1.0), ((A + B) / 2, 0.0), (A + 0.25 * (B - A), 0.5)):
        assert gate.position(r, a, b, u) == pytest.approx(want)
    # with paired scatter (the same packing in both rows) the estimate stays unbiased
    rng = np.random.default_rng(20261220)
    seps, pos = [], []
    for _ in range(400):
        pk = rng.normal(0, 1.0, (h, F))
        aa, bb = A + pk + rng.normal(0, 0.5, (h, F)), B + pk + rng.normal(0, 0.5, (h, F))
        seps.append(gate.separation(aa, bb, u))
        pos.append(gate.position(A + rng.normal(0, 1.0, F), aa, bb, u))
    assert np.mean(seps) == pytest.approx(12.0, abs=3 * np.std(seps) / 20)
    # a recording of the candidate with unit noise: s = 1 + 2 (noise . D) / |D|^2, sd 2/sqrt(12)
    # = 0.58, so the median of 400 lies within 0.15 (~4 of its standard errors) of 1
    assert np.median(pos) == pytest.approx(1.0, abs=0.15)
    # far off where neither candidate moves anything: the position stays, the ratio collapses
    far = A.copy()
    far[3:] = 4.0
    X = rng.normal(size=(12, F))
    loo = stats.loo_z(X, np.zeros(F))
    before = np.tile(B, (h, 1)) + 3.0
    jitter = rng.normal(0, 0.2, (h, F))  # the packings differ where neither candidate acts
    jitter[:, :3] = 0.0
    g = gate.judge(far, np.ones(F), before, a + jitter, b + jitter, loo)
    assert g["margin"]["position"] == pytest.approx(1.0)
    assert 1.0 < g["margin"]["ratio"] < 1.2 and g["margin"]["significant"] and g["margin"]["passed"]
    g_at = gate.judge(A, np.ones(F), before, a + jitter, b + jitter, loo)
    assert g_at["margin"]["ratio"] > 10
    # the same two candidates: nothing tells them apart
    assert np.isnan(gate.position(A, a + jitter, a + jitter, u))
    assert not gate.judge(A, np.ones(F), before, a + jitter, a + jitter, loo)["margin"]["passed"]


def test_two_looks_keep_the_false_claim_rate_at_alpha():
    """Pocock's constant level for the paired t at 4 and 8 held-out packings: a claim at
    either look for an effect that improves nothing has probability <= 0.05; the level of one
    look (0.05) or the normal-theory constant (0.0304) used at both looks would exceed it."""
    assert gate.LOOKS == (4, 8)
    assert 0.045 < gate.sequential_level(gate.LOOK_ALPHA) <= 0.05
    assert gate.sequential_level(0.0304) > 0.05
    assert gate.sequential_level(0.05) > 0.075
    # one look at its own level is the plain t-test: its rate is the level
    assert gate.sequential_level(0.05, looks=(4,)) == pytest.approx(0.05, abs=0.002)


def _record(t_mean, significant, position, within, p_res):
    return {"passed": bool(significant and position >= gate.MARGIN and within),
            "improvement": {"mean_log_ratio": t_mean, "significant": significant},
            "margin": {"position": position, "ratio": 1.0, "passed": position >= gate.MARGIN},
            "residual": {"within": within, "p_bonferroni": p_res}}


def test_only_a_narrowly_failed_gate_is_borderline():
    assert gate.borderline(_record(0.49, False, 0.9, True, 0.4))          # not yet significant
    assert gate.borderline(_record(0.49, True, 0.3, False, 0.01))         # margin and residual narrow
    assert not gate.borderline(_record(1.2, True, 0.9, True, 0.4))        # passed: decided
    assert not gate.borderline(_record(-0.1, False, 0.9, True, 0.4))      # fits worse: decided
    assert not gate.borderline(_record(0.49, True, 0.1, True, 0.4))       # margin far short
    assert not gate.borderline(_record(0.49, True, 0.9, False, 0.001))    # residual far out
    assert not gate.borderline(_record(0.49, True, float("nan"), True, 0.4))  # not told apart


class _Looks(dg.Diagnosis):
    """The gate's loop with scripted looks: each look returns the next record."""

    def __init__(self, records):
        self.sim, self.n, self.grown, self.series, self.timing = ToySimulator(), 12, [], {}, {}
        self.log, self.records, self.seen = (lambda *a: None), list(records), []

    def _look(self, ranking, loo):
        self.seen.append(self.heldout)
        s = {**self.records.pop(0), "effect": "drag_ramp", "value": 0.2}
        s["improvement"] = {**s["improvement"], "t": 1.0, "critical": 3.0}
        return {"single": s, "pair": None, "pairs": [], "outcome": gate.outcome(s, None)}


def test_a_borderline_gate_looks_again_on_new_packings_and_stops_at_the_budget():
    narrow, clear = _record(0.49, False, 1.43, True, 0.4), _record(1.5, True, 4.0, True, 0.5)
    d = _Looks([narrow, clear])
    out = d._gate([], None)
    assert d.seen == [[8, 9, 10, 11], [8, 9, 10, 11, 12, 13, 14, 15]]
    assert sorted(d.series) == [12, 13, 14, 15]  # baseline drags of the new packings
    assert out["outcome"] == "single" and [x["outcome"] for x in out["looks"]] == ["unidentified", "single"]
    d = _Looks([narrow, narrow, narrow])
    out = d._gate([], None)
    assert len(d.seen) == 2 and out["outcome"] == "unidentified"  # the budget: two looks
    d = _Looks([_record(-0.2, False, 1.43, True, 0.4)])
    assert d._gate([], None)["outcome"] == "unidentified" and d.seen == [[8, 9, 10, 11]]


def test_the_held_out_packings_only_veto_the_fit_packings_variant():
    # both variants pass the residual test: the fit packings' choice stands, even when the
    # other is nearer the recording on the held-out packings (the own generator's 1st-order
    # low-pass, 5.70 vs 5.43)
    assert gate.choose_variant([True, True], [5.70, 5.43]) == 0
    # the fit packings' variant leaves a residual outside the null, another does not: vetoed
    # (the rig's 2nd-order Butterworth), and among several passing the nearest is taken
    assert gate.choose_variant([False, True], [4.0, 6.0]) == 1
    assert gate.choose_variant([False, True, True], [4.0, 6.0, 5.0]) == 2
    # nothing passes: there is nothing to veto with, the fit packings' variant goes to the gate
    assert gate.choose_variant([False, False], [6.0, 4.0]) == 0


def test_pair_fit_recovers_two_additive_shifts():
    e1, e2 = fx.EFFECTS["pulley_friction"], fx.EFFECTS["sensor_lowpass"]
    F = 8
    s1, s2 = np.r_[np.ones(4), np.zeros(4)], np.r_[np.zeros(4), np.ones(4)]
    t1 = [(u, u * s1) for u in (0.2, 0.4)]
    t2 = [(u, 100 * u * s2) for u in (0.01, 0.02)]
    r = 0.3 * s1 + 100 * 0.02 * s2
    p = fit.fit_pair(e1, e2, r, np.zeros(F), np.ones(F), t1, t2)
    assert p["values"][0] == pytest.approx(0.3, abs=0.02)
    assert p["values"][1] == pytest.approx(50.0, rel=0.05)
    assert p["explained"] > 0.99


def test_interp_matrix_is_the_linear_map_of_interp_shift():
    rng = np.random.default_rng(11)
    table = [(0.3, rng.normal(size=5)), (0.1, rng.normal(size=5)), (0.6, rng.normal(size=5))]
    grid = np.linspace(-0.2, 0.9, 23)  # below 0, between the points, beyond the last
    A, order = fit.interp_matrix([u for u, _ in table], grid)
    Y = np.array([np.zeros(5) if k < 0 else table[k][1] for k in order])
    for g, u in enumerate(grid):
        assert A[g] @ Y == pytest.approx(fit.interp_shift(table, u))


def _rows(mean: np.ndarray, deviations: np.ndarray) -> np.ndarray:
    return mean[None, :] + deviations


def test_the_fingerprints_sampling_noise_is_propagated_to_the_fitted_value():
    """A linear fingerprint: every one of F features shifts by a per unit of the coordinate,
    the table's one point (u = 1) is the mean of n packings' paired differences whose scatter
    gives that mean a standard error s per feature. The least-squares fit of a recording at u0,
    u* = u0 a sum(Y) / sum(Y^2) with Y the drawn shifts:
    - noise independent between features: spread u0 s / (a sqrt F), median below u0 by the
      attenuation of a noisy regressor, a^2 / (a^2 + s^2 (F - 1) / F);
    - noise common to all features (one packing moves them together): spread u0 s / a, not
      reduced by the number of features, median u0.
    The standard error is estimated from the n rows, so the draws are Student-t with n - 1
    degrees of freedom, and the spread (half the 16-84 % range) carries t's 84 % quantile."""
    e = fx.EFFECTS["grain_friction"]  # coordinate = mu - mu_gg, prior coordinates -0.26..0.54
    F, n, a, s, u0 = 4, 5, 10.0, 1.0, 0.3
    sigma = s * math.sqrt(n)  # the rows' own sd: the mean of n has se s
    t84 = float(scipy_stats.t.ppf(0.84, n - 1))
    # independent: orthonormal contrasts (columns orthogonal to each other and to the mean)
    q, _ = np.linalg.qr(np.c_[np.ones(n), np.random.default_rng(3).normal(size=(n, F))])
    independent = q[:, 1:F + 1] * sigma * math.sqrt(n - 1)
    common = np.repeat(q[:, [1]], F, axis=1) * sigma * math.sqrt(n - 1)
    table = [(1.0, np.full(F, a))]
    r = np.full(F, a * u0)
    zero, one = np.zeros(F), np.ones(F)
    got = fit.fingerprint_spread(e, r, zero, one, table, [_rows(table[0][1], independent)])
    assert got["sd"] == pytest.approx(t84 * u0 * s / (a * math.sqrt(F)), rel=0.12)
    attenuated = u0 * a * a / (a * a + s * s * (F - 1) / F)
    assert got["median"] == pytest.approx(fx.from_coordinate(e, attenuated), abs=0.003)
    got = fit.fingerprint_spread(e, r, zero, one, table, [_rows(table[0][1], common)])
    assert got["sd"] == pytest.approx(t84 * u0 * s / a, rel=0.12)
    assert got["median"] == pytest.approx(fx.from_coordinate(e, u0), abs=0.004)
    # rows without scatter: no spread; the fit reports it beside the chi2 interval
    flat = [_rows(table[0][1], np.zeros((n, F)))]
    assert fit.fingerprint_spread(e, r, zero, one, table, flat)["sd"] == pytest.approx(0, abs=0.003)
    entry = fit.fit_single(e, r + np.array([0.5, -0.5, 0.5, -0.5]), zero, one, table,
                           table_rows=[_rows(table[0][1], common)])
    par = entry["parameters"]["mu_grain"]
    assert par["sd"] == pytest.approx(math.hypot(par["sd_chi2"], par["sd_fingerprint"]))
    assert par["sd_fingerprint"] == pytest.approx(t84 * u0 * s / a, rel=0.2) and par["sd_chi2"] > 0


def test_the_recordings_measurement_error_is_propagated_to_the_fitted_value():
    """A linear fingerprint: feature 0 (the tether's lag) shifts by a per unit of the
    coordinate, the other F - 1 by b. The recording's feature 0 has a measurement sd e, which
    its sd in the fit holds in quadrature (sd0 = hypot(1, e)). The weighted least-squares
    fit moves by (a / sd0^2) / (a^2 / sd0^2 + (F - 1) b^2) per unit error of feature 0: the
    spread is e times that. No error, no spread; fit_single adds it to its sd in quadrature."""
    e = fx.EFFECTS["grain_friction"]
    F, a, b, err, u0 = 4, 10.0, 2.0, 1.0, 0.1
    table = [(0.5, np.array([0.5 * a] + [0.5 * b] * (F - 1)))]
    r = np.array([a * u0] + [b * u0] * (F - 1))
    r_err = np.array([err] + [0.0] * (F - 1))
    sd = stats.with_error(np.ones(F), r_err)
    assert sd[0] == pytest.approx(math.sqrt(2)) and (sd[1:] == 1).all()
    want = err * (a / sd[0] ** 2) / (a * a / sd[0] ** 2 + (F - 1) * b * b)
    got = fit.measurement_spread(e, r, r_err, np.zeros(F), sd, table)
    assert got["sd"] == pytest.approx(want, rel=0.1)
    # the median of 400 draws has a standard error of about 1.25 want / 20 = 0.005
    assert got["median"] == pytest.approx(fx.from_coordinate(e, u0), abs=0.015)
    assert fit.measurement_spread(e, r, np.zeros(F), np.zeros(F), sd, table)["sd"] == 0.0
    par = fit.fit_single(e, r, np.zeros(F), sd, table, r_err=r_err)["parameters"]["mu_grain"]
    assert par["sd"] == pytest.approx(math.hypot(par["sd_chi2"], par["sd_measurement"]))
    # in the mismatch test's z, the error adds to the ensemble's sd widened for its mean
    n, x, m, s = 12, np.array([3.0]), np.array([0.0]), np.array([1.0])
    z = stats.zscore(x, m, stats.with_error(s, np.array([2.0]), n), n)
    assert z[0] == pytest.approx(3.0 / math.sqrt(1 + 1 / n + 4.0))


def test_the_recordings_own_packing_scatter_is_measured_on_the_fit_packings():
    """Each fit packing taken as the recording: its features plus the fitted shift, against the
    mean of the others. Linear fingerprint a per unit on F features; the packings deviate by
    c_j on every feature at once (a stronger packing raises every force statistic), so the fit
    of packing j moves by (c_j - mean of the others) / a = n / (n - 1) (c_j - mean c) / a: its
    sd is n / (n - 1) sd(c) / a, not reduced by F. Deviations independent between features
    average over them: sd / sqrt(F)."""
    e = fx.EFFECTS["grain_friction"]
    F, n, a, u_fit = 6, 8, 10.0, 0.1
    c = np.linspace(-1.5, 1.5, n)
    c = (c - c.mean()) / c.std(ddof=1)  # sd 1
    table = [(0.5, np.full(F, 0.5 * a))]
    r = np.full(F, a * u_fit)
    X = np.repeat(c[:, None], F, axis=1) + 3.0  # any common level
    got = fit.packing_spread(e, r, X, np.ones(F), table, u_fit)
    assert got["sd"] == pytest.approx(n / (n - 1) / a, rel=0.03)
    assert got["median"] == pytest.approx(fx.from_coordinate(e, u_fit), abs=0.002)
    rng = np.random.default_rng(13)
    independent = rng.normal(size=(n, F))
    got = fit.packing_spread(e, r, independent, np.ones(F), table, u_fit)
    want = n / (n - 1) * np.std(independent.mean(axis=1), ddof=1) / a
    assert got["sd"] == pytest.approx(want, rel=0.05)
    # fit_single reports it as the recording's part of sd
    entry = fit.fit_single(e, 3.0 + r, np.full(F, 3.0), np.ones(F), table, X_fit=X)  # fitted at u_fit
    par = entry["parameters"]["mu_grain"]
    assert par["sd_packing"] == pytest.approx(n / (n - 1) / a, rel=0.03) and par["sd"] == par["sd_packing"]


# --------------------------------------------------------------- the pipeline on a toy

def toy_drag(packing: int, k: float = 20000.0, v: float = 1.0, ramp: float = 0.0,
             duration: float = 0.8, dt: float = 5e-4) -> pd.DataFrame:
    """A spring-block stick-slip: the intruder sticks until T exceeds a static threshold
    drawn per slip (the packing is the random stream), then slips and the tension falls
    to a fraction of it. Sampled at 2 kHz like series.csv, with the positions."""
    rng = np.random.default_rng(7919 + packing)
    t = np.arange(dt, duration + dt / 2, dt)
    tether = v * (np.where(t < ramp, t * t / (2 * ramp), t - ramp / 2) if ramp > 0 else t)
    x, out, xs = 0.0, [], []
    threshold = rng.uniform(60, 140)
    for xt in tether:
        tension = k * (xt - x)
        if tension > threshold:
            x += (tension - rng.uniform(0.2, 0.5) * threshold) / k
            tension = k * (xt - x)
            threshold = rng.uniform(60, 140)
        out.append(tension)
        xs.append(x)
    return pd.DataFrame({"time_s": t, "tension_N": out, "tether_x_m": 0.1 + tether,
                         "intruder_x_m": 0.1 + np.array(xs)})


class ToySimulator:
    setup = "toy"
    settings: dict = {}
    model = "toy"
    ran = 0

    def base_settings(self):
        return {"K": 20000.0, "V": 1.0}

    def drag(self, p, variables):
        return toy_drag(p, k=float(variables.get("K", 20000.0)), ramp=float(variables.get("ramp", 0.0)))

    def drags(self, jobs):
        return [self.drag(p, v) for p, v in jobs]


def write_recording(path, series, chain=(), seed=1, lead=0.12, zero=1.3, noise=0.3, rate=1000.0,
                    positions=False):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, lead + float(series["time_s"].iloc[-1]), 1 / rate)
    f = as_recorded(series, np.clip(t - lead, 0, None), 0.0, 0, chain)
    f[t < lead] = 0.0
    df = pd.DataFrame({"time_s": t, "tension_N": zero + f + rng.normal(0, noise, len(t))})
    if positions:
        for c in ("tether_x_m", "intruder_x_m"):
            df[c] = np.interp(np.clip(t - lead, 0, None), series["time_s"], series[c])
    df.to_csv(path, index=False)
    return path


EFFECTS = ["sensor_lowpass", "pulley_friction", "drag_ramp", "chain_compliance"]


def run_toy(path, tmp_path, effects=EFFECTS, positions=True):
    d = dg.Diagnosis(Recording(path), ToySimulator(), seeds=12, max_seeds=12, effect_names=effects,
                     log=lambda *a: None, use_positions=positions)
    result = d.run()
    from intruder.diagnosis import report
    report.write(d, result, tmp_path / "report")
    return result


@pytest.mark.slow
def test_toy_null_recording_claims_nothing(tmp_path):
    path = write_recording(tmp_path / "null.csv", toy_drag(500))
    r = run_toy(path, tmp_path)
    assert r["mismatch"] is False and r["diagnosis"] == "none" and r["fitted"] == {}
    assert r["start_s"] == pytest.approx(0.12, abs=2e-3)
    assert "no missing physics is claimed" in (tmp_path / "report" / "report.md").read_text()
    # what the setup can show, from the model alone: a capstan's gain grows with mu, so does
    # its expected t; the strongest pulley and the slowest low-pass are called on every drag
    det = r["detectability"]
    pulley = sorted(det["effects"]["pulley_friction"], key=lambda x: x["value"])
    ts = [x["expected_t"] for x in pulley]
    assert ts == sorted(ts) and ts[-1] > det["critical_t"]
    assert pulley[-1]["calls"] == pulley[-1]["packings"] > 0
    slow = min(det["effects"]["sensor_lowpass"], key=lambda x: x["value"])
    assert slow["calls"] == slow["packings"] and slow["power"] > 0.99


@pytest.mark.slow
@pytest.mark.parametrize("name,value", [("sensor_lowpass", 20.0), ("sensor_lowpass_2nd", 20.0),
                                        ("pulley_friction", 0.3)])
def test_toy_concealed_chain_effect_is_named_and_fitted(tmp_path, name, value):
    path = write_recording(tmp_path / "rec.csv", toy_drag(501), [(fx.EFFECTS[name], value)])
    r = run_toy(path, tmp_path)
    assert r["mismatch"] is True
    # the physics is named (a low-pass of either order is the load cell's low-pass), and the
    # variant the fit picked is the one concealed
    assert r["diagnosis"] == fx.EFFECTS[name].physics, (r["diagnosis"], r["gate"])
    assert r["variant"] == name
    par = fx.EFFECTS[name].parameter
    assert r["fitted"][par]["value"] == pytest.approx(value, rel=0.25)
    assert r["fit_after"]["chi2"] < r["fit_before"]["chi2"]
    assert (tmp_path / "report" / "recording_vs_fitted.png").exists()


@pytest.mark.slow
def test_toy_concealed_ramp_is_named_and_fitted(tmp_path):
    path = write_recording(tmp_path / "rec.csv", toy_drag(502, ramp=0.15))
    r = run_toy(path, tmp_path)
    assert r["diagnosis"] == "drag_ramp", (r["diagnosis"], r["gate"])
    assert r["fitted"]["ramp_time"]["value"] == pytest.approx(0.15, rel=0.25)


@pytest.mark.slow
def test_toy_physics_outside_the_library_is_unidentified_not_misnamed(tmp_path):
    # a load cell whose gain drifts from 1 to 2 along the drag: no library effect is that
    s = toy_drag(503)
    drift = 1.0 + s["time_s"] / s["time_s"].iloc[-1]
    s = s.assign(tension_N=s["tension_N"] * drift)
    r = run_toy(write_recording(tmp_path / "rec.csv", s), tmp_path)
    assert r["mismatch"] is True
    assert r["diagnosis"] == "unidentified", (r["diagnosis"], r["gate"])
    assert r["candidates"] and "outside the library" in (tmp_path / "report" / "report.md").read_text()


@pytest.mark.slow
def test_toy_two_effects_at_once_are_named_as_a_pair(tmp_path):
    chain = [(fx.EFFECTS["pulley_friction"], 0.3), (fx.EFFECTS["sensor_lowpass"], 20.0)]
    r = run_toy(write_recording(tmp_path / "rec.csv", toy_drag(504), chain), tmp_path,
                effects=["sensor_lowpass", "pulley_friction", "chain_compliance"])
    assert r["diagnosis"] in ("pulley_friction+sensor_lowpass", "sensor_lowpass+pulley_friction"), \
        (r["diagnosis"], r["gate"])


def test_second_order_lowpass_is_exact_for_a_ramp_and_minus_3_dB_at_its_cutoff():
    """The Butterworth's ramp response from rest, in closed form (damping ratio 1/sqrt 2,
    w_n = 2 pi f_c): y = t - 2z/w_n + exp(-z w_n t) (2z/w_n cos w_d t + (2z^2 - 1)/w_d sin w_d t);
    the steady gain of a sine at f_c is 1/sqrt 2; evenly and unevenly sampled."""
    fc = 20.0
    wn, z = 2 * math.pi * fc, 1 / math.sqrt(2)
    wd = wn * math.sqrt(1 - z * z)

    def exact(t):
        return t - 2 * z / wn + np.exp(-z * wn * t) * ((2 * z / wn) * np.cos(wd * t)
                                                       + ((2 * z * z - 1) / wd) * np.sin(wd * t))
    t = np.arange(0.0, 0.5, 1e-3)
    assert np.max(np.abs(fx.lowpass2(t, t, fc) - exact(t))) < 1e-12
    tu = np.sort(np.r_[0.0, np.random.default_rng(1).uniform(0, 0.5, 600), 0.5])
    assert np.max(np.abs(fx.lowpass2(tu, tu, fc) - exact(tu))) < 1e-5  # through the even grid
    t = np.arange(0.0, 3.0, 1e-4)
    y = fx.lowpass2(t, np.sin(2 * math.pi * fc * t), fc)
    assert np.max(np.abs(y[t > 2.0])) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    # the first-order filter at the same cut-off has the same -3 dB point but a different shape
    y1 = fx.lowpass(t, np.sin(2 * math.pi * fc * t), fc)
    assert np.max(np.abs(y1[t > 2.0])) == pytest.approx(1 / math.sqrt(2), rel=1e-3)
    assert np.max(np.abs(fx.lowpass(t[:5000], t[:5000], fc) - fx.lowpass2(t[:5000], t[:5000], fc))) > 1e-3


def test_a_family_name_selects_its_variants():
    names = [e.name for e in fx.select(["sensor_lowpass", "drag_ramp"])]
    assert names == ["drag_ramp", "sensor_lowpass", "sensor_lowpass_2nd"]
    roll = fx.select(["rolling_resistance"])
    assert [e.name for e in roll] == ["rolling_resistance", "rolling_resistance_epsd2"]
    assert {e.physics for e in roll} == {"rolling_resistance"}
    # the two laws: the same coefficient and cap; epsd2 also from the pour on (prepared)
    assert roll[0].variables(0.2, {}) == {"mu_roll": 0.2}
    assert roll[1].variables(0.2, {}) == {"mu_roll": 0.2, "roll_model": "epsd2", "prepare": "mu_roll,roll_model"}
    assert {e.physics for e in fx.select(None)} == {e.name for e in fx.EFFECTS.values() if not e.family}


def test_recording_in_kilonewtons_is_refused(tmp_path):
    path = write_recording(tmp_path / "kn.csv", toy_drag(505))
    df = pd.read_csv(path)
    df["tension_N"] /= 1000.0
    df.to_csv(path, index=False)
    with pytest.raises(rec.RecordingError, match="kN"):
        Recording(path, expected_peak=100.0)


# ------------------------------------------------------- the command line, before any run

@pytest.mark.parametrize("content,message", [
    ("time_s,force\n0,1\n", "missing column"),
    ("time_s,tension_N\n" + "".join(f"{i * 1e-3},{'nan' if i == 50 else 1.0}\n" for i in range(200)),
     "non-finite"),
    ("time_s,tension_N,intruder_wy_rad_s\n" + "".join(f"{i * 1e-3},1.0,{'inf' if i == 60 else 0.0}\n"
                                                     for i in range(200)),
     "column intruder_wy_rad_s has 1 missing or non-finite value(s), first at row 62"),
    ("time_s,tension_N\n" + "".join(f"{(i % 150) * 1e-3},1.0\n" for i in range(200)), "does not increase"),
    ("time_s,tension_N\n" + "".join(f"{i * 1e-3},1.0\n" for i in range(300)), "no drag found"),
])
def test_cli_bad_recording_exits_2_with_a_message(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.run(DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")],
                           stdout=out, stderr=err)
    assert p.returncode == 2
    assert message in (tmp_path / "stderr").read_text()
    assert not list((tmp_path / "c").glob("*/packings"))  # nothing was simulated


@pytest.mark.parametrize("args,message", [
    (["--jobs", "0"], "--jobs 0"),
    (["--seeds", "3"], "--seeds 3"),
    (["--set", "phi_gg"], "expected NAME=VALUE"),
    (["--set", "wire_gide=0"], "--set wire_gide: not a variable"),
    (["--set", "K=soft"], "--set K=soft: K is not a number"),
    (["--set", "K=nan"], "--set K=nan: K is not a number: a finite decimal number is expected"),
    (["--set", "seed=10007"], "--set seed: set by the diagnosis"),
    (["--set", "K=1", "--set", "K=2"], "--set K: given twice"),
    (["--effects", "sensor_lowpass,magic"], "unknown effect(s) magic"),
])
def test_cli_bad_arguments_exit_2_before_any_run(tmp_path, args, message):
    path = write_recording(tmp_path / "r.csv", toy_drag(506))
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.run(DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")]
                           + args, stdout=out, stderr=err)
    assert p.returncode == 2
    assert message in (tmp_path / "stderr").read_text()
    assert not list((tmp_path / "c").glob("*/packings"))



def test_cli_tether_channel_that_never_moves_exits_2_before_any_run(tmp_path):
    """The position channels used (the default) with a tether encoder that reads one value
    throughout: exit 2, the message (to a file, as a batch job sees it) names the channel and
    the way out, and nothing is simulated."""
    path = write_recording(tmp_path / "r.csv", toy_drag(509), positions=True)
    df = pd.read_csv(path)
    df["tether_x_m"] = 0.1
    df.to_csv(path, index=False)
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.run(DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")],
                           stdout=out, stderr=err)
    assert p.returncode == 2
    text = (tmp_path / "stderr").read_text()
    assert "the tether channel never moves" in text and "--no-positions" in text
    assert not list((tmp_path / "c").glob("*/packings"))

def test_cli_out_that_is_a_file_exits_2(tmp_path):
    path = write_recording(tmp_path / "r.csv", toy_drag(507))
    (tmp_path / "o").write_text("")
    p = subprocess.run(DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--out" in p.stderr and "not a folder" in p.stderr


@pytest.mark.slow
def test_sigterm_ends_the_diagnosis_and_its_liggghts_child(tmp_path):
    """SIGTERM while the baseline is being simulated: exit 130, no LIGGGHTS process of this
    cache left, and the interrupted run is not taken as finished by the next diagnosis."""
    import signal
    import time
    from intruder.diagnosis.simulator import Simulator
    cache = tmp_path / "cache"
    path = write_recording(tmp_path / "r.csv", toy_drag(508))
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        p = subprocess.Popen(DIAGNOSE + [str(path), "--out", str(tmp_path / "o"), "--cache", str(cache),
                                         "--set", "box_x=0.6", "--set", "x_stop_m=0.5"], stdout=out, stderr=err)

        def children():
            q = subprocess.run(["pgrep", "-f", f"liggghts-intruder .*{cache}"], capture_output=True, text=True)
            return [int(x) for x in q.stdout.split()]
        deadline = time.monotonic() + 120
        while not children() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert children(), "no LIGGGHTS run started"
        time.sleep(1.0)
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=60) == 130
    time.sleep(1.0)
    assert children() == [], "a LIGGGHTS child outlived the diagnosis"
    assert "interrupted" in (tmp_path / "stderr").read_text()
    sim = Simulator(cache, "calibration", {"box_x": "0.6", "x_stop_m": "0.5"}, log=lambda *a: None)
    folder = sim.packing_folder(0)
    assert folder.exists() and not sim._done(folder)


def test_deck_fingerprints_reach_both_ends_of_the_prior():
    """A deck effect's fingerprint magnitudes plus its prior's edges span the whole prior (no
    fit extrapolates beyond a simulated magnitude); chain effects are tabulated exactly over
    the prior and need none."""
    for e in fx.EFFECTS.values():
        if e.kind != "deck" or len(set(e.prior)) < 2:
            assert e.prior_edges == ()
            continue
        points = set(e.magnitudes) | set(e.prior_edges) | {e.absent}
        assert min(points) <= min(e.prior) and max(points) >= max(e.prior), e.name
    assert fx.EFFECTS["drag_ramp"].prior_edges == (0.4,)
    assert fx.EFFECTS["wall_friction"].prior_edges == (0.05, 0.8)


def test_a_prepared_effect_is_settled_with_its_variables_and_others_read_the_baseline_packing(
        tmp_path, monkeypatch):
    """A drag whose variables name some as prepared (the epsd2 rolling law: LIGGGHTS refuses
    to restart a packing written with another contact-history layout) reads a packing settled
    with those variables, in a folder of its own, and the drag-only ones (a ramp) stay out of
    the settle; every other drag reads the baseline's."""
    import json
    from intruder.diagnosis import simulator as simmod
    from intruder.diagnosis.simulator import Simulator
    calls = []

    def fake_run_stage(stage, folder, variables):
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        calls.append((stage, folder, dict(variables)))
        if stage == "settle":
            (folder / "packing.restart").write_text("packing")
        else:
            t = np.linspace(0, 1, 11)
            pd.DataFrame({"time_s": t, "tension_N": t, "tether_x_m": t, "intruder_x_m": t}).to_csv(
                folder / "series.csv", index=False)
        meta = {"status": "ok", "stage": stage}
        (folder / "meta.json").write_text(json.dumps(meta))
        return meta

    monkeypatch.setattr(simmod.runs, "run_stage", fake_run_stage)
    sim = Simulator(tmp_path, "calibration", {}, log=lambda *a: None, model="m")
    e = fx.EFFECTS["rolling_resistance_epsd2"]
    sim.drags([(3, {**e.variables(0.2, {}), "ramp": 0.1}),
               (3, fx.EFFECTS["rolling_resistance"].variables(0.2, {}))])
    settles = {str(f.relative_to(sim.settle_root)): v for s, f, v in calls if s == "settle"}
    drags = {str(f.relative_to(sim.root)): v for s, f, v in calls if s == "drag"}
    assert set(settles) == {"packings/p003", "packings/mu_roll=0.2_roll_model=epsd2/p003"}
    assert settles["packings/mu_roll=0.2_roll_model=epsd2/p003"]["roll_model"] == "epsd2"
    assert "mu_roll" not in settles["packings/p003"]
    assert "ramp" not in settles["packings/mu_roll=0.2_roll_model=epsd2/p003"]
    epsd2 = drags["drags/mu_roll=0.2_prepare=mu_roll,roll_model_ramp=0.1_roll_model=epsd2/p003"]
    assert epsd2["ramp"] == 0.1
    assert epsd2["packing"] == sim.settle_root / "packings/mu_roll=0.2_roll_model=epsd2/p003/packing.restart"
    assert "prepare" not in epsd2  # not a deck variable
    assert drags["drags/mu_roll=0.2/p003"]["packing"] == sim.settle_root / "packings/p003/packing.restart"
    assert sim.cached(3, fx.EFFECTS["rolling_resistance"].variables(0.2, {}))  # finished: status ok
    assert not sim.cached(4, fx.EFFECTS["rolling_resistance"].variables(0.2, {}))


def test_the_expected_direction_t_is_the_shifts_length_over_the_null_spread_without_its_noise():
    """The fingerprint's squared length is taken without the bias of its rows' scatter: with
    k = 3 paired drags of pure noise over F = 40 features the raw length is about sqrt(F/3)
    scatter units, the debiased squared length averages 0; with a true shift of length L it
    averages L^2. On iid unit features the members' LOO spread along any direction is the LOO
    z's (about 1.1 at n = 12), so the expected t is L over that."""
    rng = np.random.default_rng(20261224)
    n, F, k = 12, 40, 3
    X = rng.normal(size=(n, F))
    sd = np.ones(F)
    Zloo = stats.loo_z(X, np.zeros(F))
    c = math.sqrt(1 + 1 / n)

    def length2(rows):
        Z = rows / (sd * c)
        m = Z.mean(axis=0)
        return float(m @ m - Z.var(axis=0, ddof=1).sum() / k)

    noise = [rng.normal(0, math.sqrt(2), size=(k, F)) for _ in range(2000)]
    raw = np.mean([np.linalg.norm((R / c).mean(axis=0)) for R in noise])
    assert raw == pytest.approx(math.sqrt(2 * F / k) / c, rel=0.05)
    l2 = np.array([length2(R) for R in noise])
    assert abs(l2.mean()) < 3 * l2.std() / math.sqrt(len(l2))
    shift = np.zeros(F)
    shift[:4] = 3.0 * c  # length 6 in the test's z units
    l2s = np.array([length2(shift + R) for R in noise])
    assert l2s.mean() == pytest.approx(36.0, abs=3 * l2s.std() / math.sqrt(len(l2s)))
    # without scatter the expected t is the length over the LOO spread along the direction
    rows = np.tile(shift, (k, 1))
    spread = float(np.std(Zloo @ (shift / np.linalg.norm(shift)), ddof=1))
    assert stats.expected_direction_t(rows, sd, Zloo, n) == pytest.approx(6.0 / spread, rel=1e-9)
    assert 0.9 < spread < 1.4
    # a shift within its own scatter counts 0, never a negative t
    assert stats.expected_direction_t(rng.normal(0, 1, size=(k, F)) * 0.01, sd, Zloo, n) >= 0.0
    assert math.isnan(stats.expected_direction_t(rows[:1], sd, Zloo, n))


def test_the_direction_critical_t_is_the_mismatch_tests_bonferroni_level_and_power_half_there():
    n, dirs = 12, 58
    crit = stats.direction_critical(dirs, n)
    # the one-sided p at the critical t, times the directions and the three families, is alpha
    assert 3 * dirs * scipy_stats.t.sf(crit, n - 1) == pytest.approx(stats.ALPHA, rel=1e-9)
    assert stats.detection_power(crit, crit, n) == pytest.approx(0.5, abs=1e-12)
    assert stats.detection_power(0.0, crit, n) == pytest.approx(scipy_stats.t.sf(crit, n - 1))
    powers = [stats.detection_power(t, crit, n) for t in (0, 2, 4, 6, 8)]
    assert powers == sorted(powers) and powers[-1] > 0.99
    assert math.isnan(stats.detection_power(float("nan"), crit, n))


def _detect(points: dict) -> dict:
    return {"critical_t": 4.78, "n": 12, "effects": {
        name: [{"value": v, "coordinate": v, "expected_t": t, "power": stats.detection_power(t, 4.78, 12),
                "packings": k, "calls": c} for v, t, k, c in pts] for name, pts in points.items()}}


def test_the_report_names_what_a_none_does_not_rule_out_and_only_that():
    from intruder.diagnosis import report
    det = _detect({"wall_friction": [(0.05, 0.1, 3, 0), (0.8, 0.0, 3, 1)],
                   "rolling_resistance": [(0.05, 0.9, 3, 0), (0.2, 4.6, 3, 3)],
                   "rolling_resistance_epsd2": [(0.05, 0.0, 3, 0), (0.2, 7.0, 3, 2)],
                   "sensor_lowpass": [(500.0, 0.3, 8, 3), (300.0, 0.5, 8, 4)],
                   "sensor_lowpass_2nd": [(500.0, 0.3, 8, 0)]})
    # a physics is shown when any of its variants' drags are called at half of them or more
    assert report.unseen(det) == ["wall_friction (0.05-0.8)"]
    words = report.plain_words({"mismatch": False, "detectability": det})
    assert "does not rule out" in words and "wall_friction (0.05-0.8)" in words
    assert "rolling" not in words and "lowpass" not in words
    assert "rule out" not in report.plain_words({"mismatch": False, "detectability": _detect(
        {"rolling_resistance": [(0.2, 4.6, 3, 3)]})})
    rows = dict(report.detect_rows(det))
    assert rows["rolling_resistance"] == "0.05: t 0.9, 0 %, 0/3; **0.2: t 4.6, 43 %, 3/3**"
    # ordered by value; 4 of 8 called is half: shown (bold), 3 of 8 is not
    assert rows["sensor_lowpass"] == "**300: t 0.5, 0 %, 4/8**; 500: t 0.3, 0 %, 3/8"


def test_the_setup_shows_a_physics_when_half_the_drags_of_some_magnitude_of_some_variant_are_called():
    det = _detect({"wall_friction": [(0.05, 0.1, 3, 0), (0.8, 0.0, 3, 1)],
                   "rolling_resistance": [(0.05, 0.9, 3, 0), (0.2, 4.6, 3, 1)],
                   "rolling_resistance_epsd2": [(0.2, 7.0, 3, 2)],
                   "sensor_lowpass_2nd": [(300.0, 0.5, 8, 4)]})
    assert gate.shown(det) == {"rolling_resistance", "sensor_lowpass"}
    assert gate.shown(None) is None
    assert not gate.seen({"calls": 0, "packings": 0})


@pytest.mark.slow
@pytest.mark.parametrize("hidden", [{"sensor_lowpass"}, {"sensor_lowpass", "pulley_friction", "drag_ramp",
                                                         "chain_compliance"}])
def test_an_effect_the_setup_does_not_show_is_neither_candidate_nor_runner_up(tmp_path, monkeypatch, hidden):
    """A concealed pulley (the low-pass its usual runner-up): with the low-pass marked as not
    shown, the gate judges the pulley against another runner-up; with nothing shown, nothing
    is rerun and the outcome is unidentified, said in the report."""
    real = gate.shown
    monkeypatch.setattr(gate, "shown", lambda det: real(det) - hidden)
    path = write_recording(tmp_path / "rec.csv", toy_drag(501), [(fx.EFFECTS["pulley_friction"], 0.3)])
    r = run_toy(path, tmp_path)
    marks = {x["physics"]: x["shown"] for x in r["ranking"]}
    assert all(marks[p] is False for p in hidden if p in marks) and r["mismatch"] is True
    text = (tmp_path / "report" / "report.md").read_text()
    if "pulley_friction" in hidden:
        assert r["diagnosis"] == "unidentified" and r["gate"]["single"] is None and r["candidates"]
        assert "no effect the setup shows explains the mismatch" in text
        assert "No effect that this setup can show explains it" in text
    else:
        assert r["diagnosis"] == "pulley_friction", r["gate"]
        assert r["gate"]["single"]["margin"]["runner_up"] not in hidden
        assert "Not candidates for the gate" in text and "sensor_lowpass" in text
