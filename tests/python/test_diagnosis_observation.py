"""intruder.diagnosis.observation: what is compared, and a simulated drag seen as the recording
was recorded."""
import numpy as np
import pytest

from intruder.diagnosis import recording as rec
from intruder.diagnosis.ensemble import members
from intruder.diagnosis.features import feature_names
from intruder.diagnosis.observation import feature_matrix, feature_vector, observe

from diagnosis_toy import ToySimulator, toy_drag, write_recording


def test_the_comparison_spans_the_shortest_drag_and_the_drop_threshold_is_five_percent_of_the_p99(
    tmp_path,
):
    ens = members(ToySimulator(), 12, log=lambda *a: None)
    recording = rec.load(write_recording(tmp_path / "r.csv", toy_drag(600), positions=True))
    obs = observe(recording, ens, 1.0, *rec.channels(recording, use_spin=False))
    ends = [float(s["time_s"].iloc[-1]) for s in ens.series.values()]
    assert obs.t_end == pytest.approx(min(min(ends) - 0.02, float(recording.t[-1])))
    p99 = [np.percentile(s["tension_N"], 99) for s in ens.series.values()]
    assert obs.drop_min == pytest.approx(0.05 * np.median(p99))
    assert obs.names == tuple(feature_names(True, False)) and obs.positions and not obs.spin
    assert obs.position_noise == recording.position_noise and obs.rate == recording.rate
    # the recording's own measurement sd: the tether's lag only, and only with the positions
    lag = obs.names.index("tether_lag")
    assert (
        obs.r_err[lag] == recording.feature_error["tether_lag"] and np.count_nonzero(obs.r_err) <= 1
    )
    without = observe(recording, ens, 1.0, False, False)
    assert not without.positions and "tether_lag" not in without.names and not without.r_err.any()
    with pytest.raises(ValueError):
        obs.r[0] = 0.0  # an observation is a value: its arrays are read-only


def test_a_drag_seen_as_the_recording_has_the_recordings_features(tmp_path):
    """The recording of a drag (1 kHz, 0.3 N noise, a lead-in and a zero offset) and the same drag
    seen through feature_vector (the recording's rate and noise, the same start detection and
    zeroing) agree on the level, the force drops and the loading slope within their noise; a
    matrix is its rows."""
    drag = toy_drag(601)
    ens = members(ToySimulator(), 12, log=lambda *a: None)
    recording = rec.load(write_recording(tmp_path / "r.csv", drag, lead=0.2, zero=2.5))
    obs = observe(recording, ens, 1.0, False, False)
    seen = feature_vector(obs, drag, 601)
    for name in ("mean", "p90", "drop_mean", "stick_stiffness", "first_peak"):
        j = obs.names.index(name)
        assert seen[j] == pytest.approx(obs.r[j], rel=0.03), name
    X = feature_matrix(obs, [drag, toy_drag(602)], [601, 602])
    assert X.shape == (2, len(obs.names)) and np.array_equal(X[0], seen, equal_nan=True)
