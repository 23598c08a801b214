"""intruder.diagnosis.recording: every bad input refused with its reason; the drag start found;
the tether's motion onset and its error; the recording read once, and the channels it gives."""
import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis import recording as rec
from intruder.diagnosis.recording import RecordingError, detect_start, load, read_recording

from diagnosis_toy import ramped, toy_drag, write_recording


def write(tmp_path, df, name="rec.csv"):
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def synthetic(rate=1000.0, start=0.137, offset=2.0, noise=0.05, slope=400.0, seed=1):
    """Offset + noise, then a linear rise at `slope` N/s from `start` to 20 N, then a plateau."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 1.0, 1 / rate)
    f = offset + np.clip((t - start) * slope, 0, 20.0) + noise * rng.standard_normal(len(t))
    return pd.DataFrame({"time_s": t, "tension_N": f})


def test_a_good_recording_is_read(tmp_path):
    df = read_recording(write(tmp_path, synthetic()), expected_tension_N=20.0)
    assert list(df.columns) == ["time_s", "tension_N"] and len(df) == 1000


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.drop(columns=["tension_N"]), "missing column(s) tension_N"),
        (
            lambda d: d.assign(tension_N=d["tension_N"].where(d.index != 50)),
            "missing or non-finite value(s), first at row 52",
        ),
        (
            lambda d: d.assign(time_s=d["time_s"].where(d.index != 10, 0.0)),
            "time_s does not increase",
        ),
        (lambda d: d.iloc[:50], "50 samples; at least 100"),
        (lambda d: d.iloc[::10], "sampled at 100 Hz"),
        (lambda d: d.assign(tension_N=d["tension_N"] / 1000), "is it in kN"),
    ],
)
def test_bad_recordings_are_refused_with_their_reason(tmp_path, mutate, message):
    with pytest.raises(RecordingError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_recording(write(tmp_path, mutate(synthetic())), expected_tension_N=20.0)


def test_drag_start_is_found_within_a_sample(tmp_path):
    for start, seed in ((0.137, 1), (0.3004, 2), (0.05, 3)):
        d = synthetic(start=start, seed=seed)
        assert detect_start(d["time_s"], d["tension_N"]) == pytest.approx(start, abs=1e-3)


def test_no_drag_is_an_error():
    t = np.arange(0, 1, 1e-3)
    with pytest.raises(RecordingError, match="no drag found"):
        detect_start(t, 1 + 0.01 * np.random.default_rng(0).standard_normal(len(t)))


def test_the_onset_of_a_step_start_is_the_start_and_a_quantised_quiet_encoder_is_not_a_start():
    """A step in velocity: the onset within 0.1 ms. An encoder that reads one value on more
    than half of its quiet samples (MAD 0) takes its sd for the noise, so a noise excursion
    is not taken for the start (it had put a cosine start 59 ms early)."""
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 0.6, 1e-3)
    x = ramped(t, 0.1003, 0.0, "uniform") + rng.normal(0, 2e-6, len(t))
    assert rec.motion_onset(t, x) == pytest.approx(0.1003, abs=1e-4)
    x = np.zeros_like(t)
    x[[3, 9, 14, 40, 41, 42, 43, 44, 45, 46, 47]] = 1e-5  # one step of noise; a burst at 40 ms
    x += ramped(t, 0.1, 0.15, "cosine")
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
        return t0, np.round((ramped(t, t0, t_r, shape) + rng.normal(0, 2e-5, len(t))) / 1e-5) * 1e-5

    scatter = np.std([rec.motion_onset(t, x) - t0 for t0, x in (one() for _ in range(100))], ddof=1)
    boot = np.median([rec.onset_sd(t, one()[1]) for _ in range(10)])
    assert 0.7 < boot / scatter < 1.3
    assert boot > 0.5e-3  # the few ms the model's uniform step-like starts do not have
    assert (
        rec.onset_sd(t, one()[1] * 0 + ramped(t, 0.1, 0.0, "uniform") + rng.normal(0, 2e-5, len(t)))
        < 0.3e-3
    )


def test_a_tether_channel_that_never_moves_is_refused_only_when_the_positions_are_used(tmp_path):
    path = write_recording(tmp_path / "rec.csv", toy_drag(503), positions=True)
    df = pd.read_csv(path)
    df["tether_x_m"] = 0.1
    df.to_csv(path, index=False)
    r = load(path)
    assert "tether" in r.onset_error and "--no-positions" in r.onset_error
    with pytest.raises(rec.RecordingError, match="never moves"):
        rec.channels(r)
    assert rec.channels(r, use_positions=False) == (False, False)


def test_recording_in_kilonewtons_is_refused(tmp_path):
    path = write_recording(tmp_path / "kn.csv", toy_drag(505))
    df = pd.read_csv(path)
    df["tension_N"] /= 1000.0
    df.to_csv(path, index=False)
    with pytest.raises(rec.RecordingError, match="kN"):
        load(path, expected_peak=100.0)
