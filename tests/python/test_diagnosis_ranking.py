"""intruder.diagnosis.ranking: every effect fitted on the fit packings, one entry per physics,
and a fit at its prior's edge given the effect's wide range."""
import pytest

from intruder.diagnosis import effects as fx
from intruder.diagnosis import mismatch
from intruder.diagnosis import recording as rec
from intruder.diagnosis.ensemble import members
from intruder.diagnosis.observation import observe
from intruder.diagnosis.ranking import rank

from diagnosis_toy import ToySimulator, toy_drag, write_recording


@pytest.mark.slow
def test_a_fit_at_the_priors_edge_is_fitted_again_on_the_wide_range(tmp_path):
    """A pulley of mu 1.2 on the toy, beyond its prior's 0.8: fitted at 0.8 it would be a bound;
    on the wide range (0-1.6) it is fitted within 25 %, no bound, and says which prior it left.
    Two low-pass variants are one physics: one entry, its variants beside it."""
    sim = ToySimulator()
    names = ["pulley_friction", "sensor_lowpass"]
    effects = fx.select(names)
    ens = members(sim, 12, log=lambda *a: None)
    recording = rec.load(
        write_recording(tmp_path / "r.csv", toy_drag(630), [(fx.EFFECTS["pulley_friction"], 1.2)])
    )
    obs = observe(recording, ens, 1.0, False, False)
    tested = mismatch.test(sim, obs, ens, effects, sim.base_settings(), 12, log=lambda *a: None)
    narrow = rank(obs, tested, effects, sim.base_settings())  # without a simulator: no widening
    par = narrow.entry("pulley_friction")["parameters"]["mu_pulley"]
    assert par["bound"] == "lower" and par["value"] == pytest.approx(0.8)
    ranking = rank(obs, tested, effects, sim.base_settings(), sim)
    par = ranking.entry("pulley_friction")["parameters"]["mu_pulley"]
    assert par["value"] == pytest.approx(1.2, rel=0.25) and "bound" not in par
    assert par["widened_from"] == [0.0, 0.8] and par["prior"] == [0.0, 1.6]
    assert ranking.entries[0]["effect"] == "pulley_friction"
    assert [x["physics"] for x in ranking.entries].count("sensor_lowpass") == 1
    assert {x["effect"] for x in ranking.variants["sensor_lowpass"]} == {
        "sensor_lowpass",
        "sensor_lowpass_2nd",
    }
