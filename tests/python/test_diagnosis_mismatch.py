"""intruder.diagnosis.mismatch: the call made on more packings while it is borderline, up to the
budget, where it goes by its lean."""
import pytest

from intruder.diagnosis import mismatch
from intruder.diagnosis import recording as rec
from intruder.diagnosis.ensemble import members
from intruder.diagnosis.observation import observe

from diagnosis_toy import ToySimulator, toy_drag, write_recording


@pytest.mark.parametrize(
    "verdicts,sizes,final",
    [
        (["null"], [12], "null"),  # clear at once: no growth
        (["borderline", "mismatch"], [12, 16], "mismatch"),  # clear on 16
        (
            ["borderline", "borderline", "borderline"],
            [12, 16, 20],
            "mismatch",
        ),  # the budget: the lean
    ],
)
def test_a_borderline_call_grows_the_ensemble_up_to_the_budget(
    tmp_path, monkeypatch, verdicts, sizes, final
):
    seen, script = [], list(verdicts)

    def scripted(x, X, floor, dirs, **kw):
        seen.append(len(X))
        return {
            "verdict": script.pop(0),
            "lean": "mismatch",
            "p": 0.03,
            "deciding": "feature",
            "n": len(X),
        }

    monkeypatch.setattr(mismatch.stats, "mismatch_test", scripted)
    sim = ToySimulator()
    ens = members(sim, 12, log=lambda *a: None)
    obs = observe(
        rec.load(write_recording(tmp_path / "r.csv", toy_drag(620))), ens, 1.0, False, False
    )
    out = mismatch.test(sim, obs, ens, [], sim.base_settings(), 20, log=lambda *a: None)
    assert seen == sizes and out.ensemble.n == sizes[-1] and len(out.X) == sizes[-1]
    assert out.result["verdict"] == final and out.mismatch == (final == "mismatch")
    assert out.result.get("borderline_at_budget", False) == (len(verdicts) == 3)
    assert ens.n == 12  # the ensemble it started from is unchanged
