"""intruder.recording: every bad input refused with its reason; the drag start found."""
import numpy as np
import pandas as pd
import pytest

from intruder.diagnosis.recording import RecordingError, detect_start, read_recording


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


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.drop(columns=["tension_N"]), "missing column(s) tension_N"),
    (lambda d: d.assign(tension_N=d["tension_N"].where(d.index != 50)), "missing or non-finite value(s), first at row 52"),
    (lambda d: d.assign(time_s=d["time_s"].where(d.index != 10, 0.0)), "time_s does not increase"),
    (lambda d: d.iloc[:50], "50 samples; at least 100"),
    (lambda d: d.iloc[::10], "sampled at 100 Hz"),
    (lambda d: d.assign(tension_N=d["tension_N"] / 1000), "is it in kN"),
])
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
