"""intruder.diagnosis.stats: the mismatch test calibrated on the ensemble (leave-one-out), its
false-alarm rate, its borderline band, and the direction test's expected t."""
import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from intruder.diagnosis import stats


def mixture(rng, n, F, minority=0.3, jump=4.0):
    """Features of n drags: Gaussian, except that a minority of packings (the intruder
    surfaced) shifts the last third of the features by `jump` sd together."""
    X = rng.normal(size=(n, F))
    group = rng.random(n) < minority
    X[group, -F // 3 :] += jump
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
        first = stats.mismatch_test(
            record,
            mixture(np.random.default_rng(rng.integers(1 << 30)), 12, F, 0.3),
            np.zeros(F),
            dirs,
        )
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
    X[:3, -F // 3 :] += 4.0  # 3 of 12 members surfaced
    minority = rng.normal(size=F)
    minority[-F // 3 :] += 4.0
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


def test_the_shrunk_correlation_keeps_a_real_correlation_and_drops_chance_ones():
    """Schafer and Strimmer's shrinkage (stats.shrunk_correlation): a correlation of 0.9 over
    400 samples stays within 0.05 of it; among 30 independent features of 12 members, whose
    sample correlations have a mean square of 1/11 = 0.09, the shrunk ones' is below 0.01 (the
    gate's metric is then near the plain sum of squares); a column missing in a sample, or
    constant, is uncorrelated with every other."""
    rng = np.random.default_rng(20261225)
    x = rng.normal(size=400)
    Z = np.c_[x, 0.9 * x + np.sqrt(1 - 0.81) * rng.normal(size=400), rng.normal(size=(400, 3))]
    C = stats.shrunk_correlation(Z)
    assert C[0, 1] == pytest.approx(0.9, abs=0.05) and C[1, 0] == C[0, 1]
    assert np.diag(C) == pytest.approx(np.ones(5)) and np.all(np.abs(C[2:, :2]) < 0.15)
    off = ~np.eye(30, dtype=bool)
    raw, shrunk = [], []
    for _ in range(50):
        Z = rng.normal(size=(12, 30))
        raw.append(np.mean(np.corrcoef(Z.T)[off] ** 2))
        shrunk.append(np.mean(stats.shrunk_correlation(Z)[off] ** 2))
    assert np.mean(raw) == pytest.approx(1 / 11, rel=0.1) and np.mean(shrunk) < 0.01
    Z = np.c_[x, x + 0.1 * rng.normal(size=400), np.ones(400), x]
    Z[3, 3] = np.nan
    C = stats.shrunk_correlation(Z)
    assert C[0, 1] > 0.9
    assert C[2] == pytest.approx([0, 0, 1, 0]) and C[3] == pytest.approx([0, 0, 0, 1])
