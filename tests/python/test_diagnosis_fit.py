"""intruder.diagnosis.fit: pairs, the fingerprint's interpolation, and the three parts of a fitted
value's uncertainty against their closed forms."""
import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from intruder.diagnosis import effects as fx
from intruder.diagnosis import fit, stats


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


def test_a_shift_quadratic_in_the_coordinate_is_interpolated_exactly():
    """Between the table's points and up to the outermost one, a shift a u + b u^2 (a linear
    or a quadratic response) comes back exactly; past it the last two points' line goes on."""
    a, b = np.array([1.0, -2.0, 0.0]), np.array([0.5, 3.0, -1.0])
    table = [(u, a * u + b * u * u) for u in (-0.2, 0.15, 0.4, 0.7)]
    for u in np.linspace(-0.2, 0.7, 19):
        assert fit.interp_shift(table, u) == pytest.approx(a * u + b * u * u, abs=1e-12)
    s04, s07 = table[2][1], table[3][1]
    assert fit.interp_shift(table, 1.0) == pytest.approx(s07 + (s07 - s04) * (0.3 / 0.3))


def test_a_table_with_two_points_at_one_coordinate_is_refused():
    """Two entries at one coordinate, or one at the baseline's 0, would put a zero under a
    quadratic's weights: the table is refused, naming the coordinate, instead of a NaN fit."""
    v = np.ones(3)
    with pytest.raises(ValueError, match="two points at coordinate 0.4"):
        fit.interp_shift([(0.1, v), (0.4, v), (0.4, 2 * v)], 0.2)
    with pytest.raises(ValueError, match="coordinate 0 "):
        fit.interp_matrix([0.0, 0.3], np.array([0.1]))


def test_the_ramps_tether_lag_is_fitted_without_the_chords_bias():
    """The tether's lag is t_r / 2 (a point-symmetric velocity profile), quadratic in the
    ramp's coordinate sqrt(t_r). Tabulated at the ramp's magnitudes and its prior's edge
    (0.05, 0.15, 0.4 s), a recording's lag of 0.1 s is fitted at t_r = 0.2 s, and 0.04 s at
    0.08 s, to the fit grid's step (401 points of sqrt(t_r): 0.6 % of t_r at 0.3 s); chords in
    sqrt(t_r) read them 4.8 % and 7 % short."""
    e = fx.EFFECTS["drag_ramp"]
    table = [(fx.fit_coordinate(e, t), np.array([t / 2])) for t in (0.05, 0.15, 0.4)]
    for truth in (0.08, 0.2, 0.3):
        got = fit.fit_single(e, np.array([truth / 2]), np.zeros(1), np.full(1, 1e-3), table)
        assert got["value"] == pytest.approx(truth, rel=6e-3)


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
    independent = q[:, 1 : F + 1] * sigma * math.sqrt(n - 1)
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
    entry = fit.fit_single(
        e,
        r + np.array([0.5, -0.5, 0.5, -0.5]),
        zero,
        one,
        table,
        table_rows=[_rows(table[0][1], common)],
    )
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
    entry = fit.fit_single(
        e, 3.0 + r, np.full(F, 3.0), np.ones(F), table, X_fit=X
    )  # fitted at u_fit
    par = entry["parameters"]["mu_grain"]
    assert (
        par["sd_packing"] == pytest.approx(n / (n - 1) / a, rel=0.03)
        and par["sd"] == par["sd_packing"]
    )


def _linear_case(rng, n=8, k=3, F=6, a=10.0, u0=0.2, common=1.0, own=0.5):
    """A recording of a linear effect (every feature shifts by a per unit of the coordinate) on a
    packing of its own, the fit packings' features, and a fingerprint from k paired drags: the
    packings deviate by a common strength c_j on every feature and by their own noise."""

    def packing(m):
        return common * rng.normal(size=(m, 1)) + own * rng.normal(size=(m, F))

    X = 3.0 + packing(n)
    r = 3.0 + packing(1)[0] + a * u0
    rows = a * 0.5 + (
        packing(k) - packing(k)
    )  # paired differences at u = 0.5: the packing cancels, noise stays
    return r, X, [(0.5, rows.mean(axis=0))], [rows]


@pytest.mark.slow
def test_the_90_percent_interval_holds_the_truth_nine_times_in_ten():
    """Over 300 recordings of a linear effect with a packing scatter common to every feature and a
    fingerprint of three noisy paired drags, the interval of fit_single (the three parts as
    central ranges in the fit coordinate: Student's t for the recording's own packing, the
    fingerprint's Student-t refits) holds the true value 0.2 in 85-95 % of them; the chi2 interval
    alone, which takes the features as independent, holds it far less often (the counter-example).
    """
    e = fx.EFFECTS["grain_friction"]
    rng = np.random.default_rng(20261224)
    truth = fx.from_coordinate(e, 0.2)
    inside = chi2_inside = 0
    trials = 300
    for _ in range(trials):
        r, X, table, rows = _linear_case(rng)
        mean, sd = stats.scale(X, np.zeros(X.shape[1]))
        par = fit.fit_single(e, r, mean, sd, table, table_rows=rows, X_fit=X)["parameters"][
            "mu_grain"
        ]
        lo, hi = par["interval"]
        inside += lo <= truth <= hi
        chi2_inside += par["low"] <= truth <= par["high"]
        assert par["interval_level"] == 0.9 and lo <= par["value"] <= hi
    assert 0.85 * trials <= inside <= 0.95 * trials, inside
    assert chi2_inside < 0.6 * trials, chi2_inside


def test_a_value_at_the_priors_edge_is_a_bound():
    """A recording shifted beyond the prior's upper end fits at that end: a lower bound on the
    parameter (the truth may lie above); one shifted the other way, at the lower end: an upper
    bound; one within: no bound."""
    e = fx.EFFECTS["grain_friction"]  # prior 0.1-0.9, coordinate mu - mu_gg
    F = 5
    table = [(0.3, np.full(F, 3.0))]
    for u, bound in ((2.0, "lower"), (-1.0, "upper"), (0.2, None)):
        par = fit.fit_single(e, np.full(F, 10.0 * u), np.zeros(F), np.ones(F), table)["parameters"][
            "mu_grain"
        ]
        assert par.get("bound") == bound and par["at_prior_edge"] == (bound is not None), u
    assert par["value"] == pytest.approx(fx.from_coordinate(e, 0.2), abs=0.01)


def test_a_fit_a_hair_inside_the_priors_edge_is_a_bound_too():
    """The exact refinement of a chain effect stops within a thousandth of the prior's range of
    its end (here its chi2 is least at 5.0002 Hz, of a 5-500 Hz prior: not the edge's 5.0
    itself, which an exact comparison would need): still a bound, f_c <= 5 Hz."""
    e = fx.EFFECTS["sensor_lowpass"]
    F = 4
    table = [(0.1, np.full(F, 1.0)), (0.2, np.full(F, 2.0))]
    u0 = fx.fit_coordinate(e, 5.0002)
    exact = lambda v: np.full(F, 2.5 - 100 * abs(fx.fit_coordinate(e, v) - u0))  # noqa: E731
    par = fit.fit_single(e, np.full(F, 2.5), np.zeros(F), np.ones(F), table, exact)["parameters"][
        "cutoff_hz"
    ]
    assert par["value"] != 5.0 and par["value"] == pytest.approx(5.0002, rel=1e-4)
    assert par["bound"] == "upper" and par["at_prior_edge"]
