"""intruder.diagnosis.effects: the measuring chain's filters exact against their closed forms, the
families, and fingerprints that span each deck effect's prior."""
import math

import numpy as np
import pytest

from intruder.diagnosis import effects as fx


def test_lowpass_is_exact_for_a_step_and_a_ramp():
    fc = 20.0
    t = np.linspace(0, 0.2, 401)
    y = fx.lowpass(t, np.ones_like(t), fc)
    assert np.allclose(y, 1.0)  # a constant passes unchanged
    tau = 1 / (2 * np.pi * fc)
    y = fx.lowpass(t, t.copy(), fc)
    # a ramp started at rest at t = 0 with y(0) = 0: y = t - tau (1 - exp(-t / tau))
    assert np.allclose(y, t - tau * (1 - np.exp(-t / tau)), atol=1e-12)


def test_second_order_lowpass_is_exact_for_a_ramp_and_minus_3_dB_at_its_cutoff():
    """The Butterworth's ramp response from rest, in closed form (damping ratio 1/sqrt 2,
    w_n = 2 pi f_c): y = t - 2z/w_n + exp(-z w_n t) (2z/w_n cos w_d t + (2z^2 - 1)/w_d sin w_d t);
    the steady gain of a sine at f_c is 1/sqrt 2; evenly and unevenly sampled."""
    fc = 20.0
    wn, z = 2 * math.pi * fc, 1 / math.sqrt(2)
    wd = wn * math.sqrt(1 - z * z)

    def exact(t):
        return (
            t
            - 2 * z / wn
            + np.exp(-z * wn * t)
            * ((2 * z / wn) * np.cos(wd * t) + ((2 * z * z - 1) / wd) * np.sin(wd * t))
        )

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
    assert (
        np.max(np.abs(fx.lowpass(t[:5000], t[:5000], fc) - fx.lowpass2(t[:5000], t[:5000], fc)))
        > 1e-3
    )


def test_a_family_name_selects_its_variants():
    names = [e.name for e in fx.select(["sensor_lowpass", "drag_ramp"])]
    assert names == ["drag_ramp", "sensor_lowpass", "sensor_lowpass_2nd"]
    roll = fx.select(["rolling_resistance"])
    assert [e.name for e in roll] == ["rolling_resistance", "rolling_resistance_epsd2"]
    assert {e.physics for e in roll} == {"rolling_resistance"}
    # the two laws: the same coefficient and cap; epsd2 also from the pour on (prepared)
    assert roll[0].variables(0.2, {}) == {"mu_roll": 0.2}
    assert roll[1].variables(0.2, {}) == {
        "mu_roll": 0.2,
        "roll_model": "epsd2",
        "prepare": "mu_roll,roll_model",
    }
    assert {e.physics for e in fx.select(None)} == {
        e.name for e in fx.EFFECTS.values() if not e.family
    }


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


def test_the_intruders_own_properties_are_deck_effects_of_the_settle_or_the_drag():
    """The intruder's density is a drag-stage variable (relative to the grains' density the
    drag uses); its diameter and its friction with the grains act from the pour on (the bed is
    settled around it: 'prepare'). Density and diameter are fitted in log(ratio): a coordinate
    0 when absent, symmetric for a ratio and its inverse."""
    dens, diam, fric = (
        fx.EFFECTS[n] for n in ("intruder_density", "intruder_diameter", "intruder_friction")
    )
    assert dens.variables(0.4, {"rho": 2500.0}) == {"rho_intr": pytest.approx(1000.0)}
    assert dens.variables(0.4, {}) == {"rho_intr": pytest.approx(0.4 * 2650.0)}
    assert diam.variables(1.6, {}) == {"d_intr_ratio": 1.6, "prepare": "d_intr_ratio"}
    assert fric.variables(0.1, {}) == {"mu_intr": 0.1, "prepare": "mu_intr"}
    assert fric.absent == pytest.approx(fx.MU_GG) and dens.absent == diam.absent == 1.0
    for e in (dens, diam):
        assert fx.fit_coordinate(e, 1.0) == 0.0
        assert fx.fit_coordinate(e, 2.0) == pytest.approx(-fx.fit_coordinate(e, 0.5))
        assert fx.from_coordinate(e, fx.fit_coordinate(e, 1.7)) == pytest.approx(1.7)
    assert diam.prior_edges == (0.6, 2.0) and dens.prior_edges == (0.2, 3.0)


def test_two_effects_from_the_pour_on_keep_both_in_the_packings_variables():
    """A pair of effects that both act from the pour on (the epsd2 law and a larger intruder)
    settles its packing with the variables of both; a chain effect adds none."""
    epsd2, diam, lp = (
        fx.EFFECTS["rolling_resistance_epsd2"],
        fx.EFFECTS["intruder_diameter"],
        fx.EFFECTS["sensor_lowpass"],
    )
    d = fx.deck_of([(epsd2, 0.2), (diam, 1.5), (lp, 20.0)], {}, {"dense": 1, "prepare": "dense"})
    assert d == {
        "mu_roll": 0.2,
        "roll_model": "epsd2",
        "d_intr_ratio": 1.5,
        "dense": 1,
        "prepare": "dense,mu_roll,roll_model,d_intr_ratio",
    }
    assert fx.deck_of([(fx.EFFECTS["drag_ramp"], 0.1)], {}) == {"ramp": 0.1}


def test_the_material_and_the_spring_come_from_the_decks(tmp_path, monkeypatch):
    """The absent values of the material's effects and the density the intruder's is relative
    to are inputs/material.in's defaults (read on first use), the spring's K the drag's own:
    a deck with another friction angle and density moves them, and no K is assumed."""
    import shutil

    from intruder import decks, paths

    d = decks.deck_variables()
    assert fx.MU_GG == pytest.approx(math.tan(math.radians(float(d["phi_gg"]))))
    assert fx.MU_GW == pytest.approx(math.tan(math.radians(float(d["phi_gw"]))))
    assert fx.E_REST == float(d["e_rest"]) and fx.RHO == float(d["rho"])
    comp = fx.EFFECTS["chain_compliance"]
    assert comp.variables(1.5, {"K": 20000.0}) == {"K": pytest.approx(8000.0)}
    with pytest.raises(KeyError):
        comp.variables(1.5, {})
    other = tmp_path / "inputs"
    shutil.copytree(paths.find_inputs(), other)
    text = (other / "material.in").read_text()
    text = text.replace("variable phi_gg     index 19.8", "variable phi_gg     index 30")
    text = text.replace("variable rho        index 2650", "variable rho        index 2500")
    (other / "material.in").write_text(text)
    monkeypatch.setenv("INTRUDER_INPUTS", str(other))
    fx.material.cache_clear()
    fx._table.cache_clear()
    try:
        assert fx.MU_GG == pytest.approx(math.tan(math.radians(30.0)))
        assert fx.EFFECTS["grain_friction"].absent == pytest.approx(math.tan(math.radians(30.0)))
        assert fx.EFFECTS["intruder_density"].variables(0.4, {}) == {
            "rho_intr": pytest.approx(1000.0)
        }
    finally:
        monkeypatch.delenv("INTRUDER_INPUTS")
        fx.material.cache_clear()
        fx._table.cache_clear()
    assert fx.MU_GG == pytest.approx(math.tan(math.radians(19.8)))
