"""intruder.diagnosis.gate: the claim gate's three conditions, its two looks, the variant veto and
the effects the set-up shows."""
import numpy as np
import pytest

from intruder.diagnosis import gate, stats

from intruder.diagnosis.ensemble import members
from intruder.diagnosis.fingerprints import Fingerprints
from intruder.diagnosis.mismatch import MismatchTest
from intruder.diagnosis.ranking import Ranking

from diagnosis_toy import ToySimulator, detect_points


def uncorrelated_loo(n: int, F: int, seed: int) -> np.ndarray:
    """A LOO sample of `n` members whose `F` columns are exactly uncorrelated (orthogonal,
    centred, sd 1; n > F): the gate's metric is then the plain sum of squares, so a test of the
    position's logic is not blurred by the chance correlations of a few random members."""
    X = np.random.default_rng(seed).normal(size=(n, F))
    Q, _ = np.linalg.qr(X - X.mean(axis=0))
    return Q * np.sqrt(n - 1)


def test_paired_improvement_and_the_gate():
    rng = np.random.default_rng(4)
    F = 20
    r = np.zeros(F)
    sd = np.ones(F)
    before = rng.normal(3.0, 1.0, size=(4, F))  # far from the recording
    after = rng.normal(0.0, 1.0, size=(4, F))  # the effect brings the model to it
    similar = after + rng.normal(0, 0.1, size=after.shape)
    X = rng.normal(size=(12, F))
    loo = stats.loo_z(X, np.zeros(F))
    g = gate.judge(r, sd, before, after, {}, loo)
    assert g["improvement"]["significant"] and g["residual"]["within"] and g["passed"]
    # a runner-up that fits as well: no margin, not named
    g2 = gate.judge(r, sd, before, after, {"b": similar}, loo)
    assert not g2["margin"]["passed"] and not g2["passed"]
    assert gate.outcome(g2, None) == "unidentified"
    # an improvement that leaves a residual far outside the null: pairs are needed
    half = rng.normal(2.2, 1.0, size=(4, F))  # d falls by ~half: significant at the look level
    g3 = gate.judge(r, sd, before, half, {}, loo)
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
    g = gate.judge(found, sd, before, after, {}, loo)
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
    g = gate.judge(r, np.ones(F), before, after, {}, loo)
    # d in units, without correlations: before 3 * 16 / s^2 over features 1-3; after 16 on the
    # one packing, 0 elsewhere
    want_before = np.sum((4.0 / s[1:4]) ** 2)
    plain_metric = gate.uncorrelated(r, u)
    assert plain_metric.distances(before) == pytest.approx([want_before] * 4)
    assert plain_metric.distances(after)[1] == pytest.approx(16.0)
    # the gate's own distances carry the members' shrunk correlation: independent features,
    # so within 10 % of those
    assert g["d_before"] == pytest.approx([want_before] * 4, rel=0.1)
    assert g["d_after"][1] == pytest.approx(16.0, rel=0.1)
    # on that packing the effect still fits better than the baseline (16 < ~43) ...
    assert g["d_after"][1] < g["d_before"][1]
    # ... where with the plain sd the one feature would make it fit worse (16 s^2 ~ 530)
    plain = gate.uncorrelated(r, np.ones(F)).distances(after)[1]
    assert plain == pytest.approx(16.0 * s[0] ** 2)
    assert plain > gate.uncorrelated(r, np.ones(F)).distances(before)[1]


def test_the_margin_must_be_a_consistent_lead_over_the_runner_up():
    """The held-out packings choose the candidate and measure its lead, so the lead is tested:
    its paired t on log(d_runner / d_candidate) above the look's critical value. Distances
    built (one feature) to give per-packing ratios d_runner / d_candidate."""
    r, sd = np.zeros(1), np.ones(1)
    before, after = np.full((4, 1), 10.0), np.ones((4, 1))  # d_before 100, d_after 1
    loo = stats.loo_z(np.random.default_rng(5).normal(size=(12, 1)), np.zeros(1))

    def margin(ratios):
        runner = np.sqrt(np.asarray(ratios, float))[:, None]  # d_runner = ratio
        return gate.judge(r, sd, before, after, {"b": runner}, loo)["margin"]

    # the own generator's subtle rolling resistance named pulley friction: 1.84, 3.10, 0.83,
    # 1.98 on the four packings; the recording lies beyond the candidate on the axis (position
    # 8.6, by hand: (1.3588^2 - 1) / (0.35883^2 - 0.12146 / 4)), the lead is not consistent
    m = margin([1.84, 3.10, 0.83, 1.98])
    assert m["ratio"] == pytest.approx(1.75, abs=0.01) and not m["significant"] and not m["passed"]
    assert m["position"] == pytest.approx(8.60, abs=0.02)
    assert m["d_runner"] == pytest.approx(
        [1.84, 3.10, 0.83, 1.98]
    )  # per packing, in diagnosis.json
    assert m["t"] == pytest.approx(2.05, abs=0.02) and m["critical"] == pytest.approx(
        3.04, abs=0.01
    )
    # the rig's subtle chain compliance with positions: a lead on every packing
    m = margin([2.54, 2.09, 2.60, 6.34])
    assert m["significant"] and m["passed"] and m["t"] == pytest.approx(4.5, abs=0.1)
    # a borderline record keeps going to the second look when the lead is only inconsistent
    rec = {
        "passed": False,
        "improvement": {"mean_log_ratio": 1.0, "significant": True},
        "margin": margin([1.84, 3.10, 0.83, 1.98]),
        "residual": {"within": True, "p_bonferroni": 1.0},
    }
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
        assert gate.uncorrelated(r, u).position(a, b) == pytest.approx(want)
    # with paired scatter (the same packing in both rows) the estimate stays unbiased
    rng = np.random.default_rng(20261220)
    seps, pos = [], []
    for _ in range(400):
        pk = rng.normal(0, 1.0, (h, F))
        aa, bb = A + pk + rng.normal(0, 0.5, (h, F)), B + pk + rng.normal(0, 0.5, (h, F))
        seps.append(gate.separation(aa, bb, u))
        pos.append(gate.uncorrelated(A + rng.normal(0, 1.0, F), u).position(aa, bb))
    assert np.mean(seps) == pytest.approx(12.0, abs=3 * np.std(seps) / 20)
    # a recording of the candidate with unit noise: s = 1 + 2 (noise . D) / |D|^2, sd 2/sqrt(12)
    # = 0.58, so the median of 400 lies within 0.15 (~4 of its standard errors) of 1
    assert np.median(pos) == pytest.approx(1.0, abs=0.15)
    # far off where neither candidate moves anything: the position stays, the ratio collapses
    far = A.copy()
    far[3:] = 4.0
    loo = uncorrelated_loo(24, F, 11)
    before = np.tile(B, (h, 1)) + 3.0
    jitter = rng.normal(0, 0.2, (h, F))  # the packings differ where neither candidate acts
    jitter[:, :3] = 0.0
    g = gate.judge(far, np.ones(F), before, a + jitter, {"b": b + jitter}, loo)
    assert g["margin"]["position"] == pytest.approx(1.0)
    assert 1.0 < g["margin"]["ratio"] < 1.2 and g["margin"]["significant"] and g["margin"]["passed"]
    g_at = gate.judge(A, np.ones(F), before, a + jitter, {"b": b + jitter}, loo)
    assert g_at["margin"]["ratio"] > 10
    # the same two candidates: nothing tells them apart
    assert np.isnan(gate.uncorrelated(A, u).position(a + jitter, a + jitter))
    assert not gate.judge(A, np.ones(F), before, a + jitter, {"b": a + jitter}, loo)["margin"][
        "passed"
    ]


def test_two_looks_keep_the_false_claim_rate_at_alpha():
    """Pocock's constant level for the paired t at 4 and 8 held-out packings: a claim at
    either look for an effect that improves nothing has probability <= 0.05; the level of one
    look (0.05) or the normal-theory constant (0.0304) used at both looks would exceed it, and
    so would the two looks' level used at three looks (4, 8, 12), which needs 0.0215."""
    assert gate.LOOKS == (4, 8)
    assert 0.045 < gate.sequential_level(gate.LOOK_ALPHA) <= 0.05
    assert gate.sequential_level(0.0304) > 0.05
    assert gate.sequential_level(0.05) > 0.075
    assert gate.sequential_level(gate.LOOK_ALPHA, looks=(4, 8, 12)) > 0.06
    assert gate.sequential_level(0.0215, looks=(4, 8, 12)) <= 0.0505
    # one look at its own level is the plain t-test: its rate is the level
    assert gate.sequential_level(0.05, looks=(4,)) == pytest.approx(0.05, abs=0.002)


def _record(t_mean, significant, position, within, p_res):
    return {
        "passed": bool(significant and position >= gate.MARGIN and within),
        "improvement": {"mean_log_ratio": t_mean, "significant": significant},
        "margin": {"position": position, "ratio": 1.0, "passed": position >= gate.MARGIN},
        "residual": {"within": within, "p_bonferroni": p_res},
    }


def test_only_a_narrowly_failed_gate_is_borderline():
    assert gate.borderline(_record(0.49, False, 0.9, True, 0.4))  # not yet significant
    assert gate.borderline(_record(0.49, True, 0.3, False, 0.01))  # margin and residual narrow
    assert not gate.borderline(_record(1.2, True, 0.9, True, 0.4))  # passed: decided
    assert not gate.borderline(_record(-0.1, False, 0.9, True, 0.4))  # fits worse: decided
    assert not gate.borderline(_record(0.49, True, 0.1, True, 0.4))  # margin far short
    assert not gate.borderline(_record(0.49, True, 0.9, False, 0.001))  # residual far out
    assert not gate.borderline(_record(0.49, True, float("nan"), True, 0.4))  # not told apart


def _scripted_gate(monkeypatch, records):
    """gate.claim with scripted looks (each returns the next record) over the toy's drags: the
    held-out packings each look was judged on, the claim's result."""
    seen = []

    def look(sim, obs, tested, ranking, cands, ensemble, heldout, before, base, log):
        assert len(before) == len(heldout) and all(p in ensemble.series for p in heldout)
        seen.append(list(heldout))
        s = {**records.pop(0), "effect": "drag_ramp", "value": 0.2}
        s["improvement"] = {**s["improvement"], "t": 1.0, "critical": 3.0}
        return {"single": s, "pair": None, "pairs": [], "outcome": gate.outcome(s, None)}, {}

    monkeypatch.setattr(gate, "look", look)
    monkeypatch.setattr(
        gate, "feature_matrix", lambda obs, series, packings, chain=(): np.zeros((len(series), 2))
    )
    sim = ToySimulator()
    ens = members(sim, 12, log=lambda *a: None)
    tested = MismatchTest(ens, np.zeros((12, 2)), Fingerprints({}, {}), {"Zloo": np.zeros((12, 2))})
    ranking = Ranking(
        ({"effect": "drag_ramp", "physics": "drag_ramp", "explained": 0.5, "value": 0.2},),
        {},
        np.zeros(2),
        np.ones(2),
    )
    out = gate.claim(sim, None, tested, ranking, None, sim.base_settings(), log=lambda *a: None)
    return seen, out


def test_a_borderline_gate_looks_again_on_new_packings_and_stops_at_the_budget(monkeypatch):
    narrow, clear = _record(0.49, False, 1.43, True, 0.4), _record(1.5, True, 4.0, True, 0.5)
    seen, out = _scripted_gate(monkeypatch, [narrow, clear])
    assert seen == [[8, 9, 10, 11], [8, 9, 10, 11, 12, 13, 14, 15]]
    assert sorted(set(out.ensemble.series) - set(range(12))) == [
        12,
        13,
        14,
        15,
    ]  # their baseline drags
    assert out.heldout == (8, 9, 10, 11, 12, 13, 14, 15) and len(out.before) == 8
    assert out.outcome == "single" and [x["outcome"] for x in out.record["looks"]] == [
        "unidentified",
        "single",
    ]
    seen, out = _scripted_gate(monkeypatch, [narrow, narrow, narrow])
    assert len(seen) == 2 and out.outcome == "unidentified"  # the budget: two looks
    seen, out = _scripted_gate(monkeypatch, [_record(-0.2, False, 1.43, True, 0.4)])
    assert out.outcome == "unidentified" and seen == [[8, 9, 10, 11]]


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


def test_the_setup_shows_a_physics_when_half_the_drags_of_some_magnitude_of_some_variant_are_called():
    det = detect_points(
        {
            "wall_friction": [(0.05, 0.1, 3, 0), (0.8, 0.0, 3, 1)],
            "rolling_resistance": [(0.05, 0.9, 3, 0), (0.2, 4.6, 3, 1)],
            "rolling_resistance_epsd2": [(0.2, 7.0, 3, 2)],
            "sensor_lowpass_2nd": [(300.0, 0.5, 8, 4)],
        }
    )
    assert gate.shown(det) == {"rolling_resistance", "sensor_lowpass"}
    assert gate.shown(None) is None
    assert not gate.seen({"calls": 0, "packings": 0})


def _candidates(monkeypatch, r, rows, explained):
    """gate.look with the candidates' held-out rows given (no rerun), `rows` {effect: rows} and
    `explained` {effect: share} in the fit packings' order: its single record and the effects
    it reran."""
    entries = [
        {"effect": e, "physics": e, "explained": explained[e], "value": 1.0} for e in explained
    ]
    reran = []

    def pick(sim, obs, ensemble, heldout, ranking, entry, loo, base, log):
        reran.append(entry["effect"])
        return entry, gate.Rerun(
            ((entry["effect"], entry["value"]),), (), (), rows[entry["effect"]]
        )

    monkeypatch.setattr(gate, "pick_variant", pick)
    monkeypatch.setattr(gate, "needs_pair", lambda single: False)  # the arbitration alone
    F = len(r)
    loo = uncorrelated_loo(max(12, F + 2), F, 3)
    tested = MismatchTest(None, np.zeros((len(loo), F)), Fingerprints({}, {}), {"Zloo": loo})
    ranking = Ranking(tuple(entries), {}, np.zeros(F), np.ones(F))
    obs = type("Obs", (), {"r": np.asarray(r, float), "names": tuple(f"f{i}" for i in range(F))})()
    before = np.full((4, F), 5.0)
    out, _ = gate.look(
        None, obs, tested, ranking, list(entries), None, [8, 9, 10, 11], before, {}, lambda *a: None
    )
    return out["single"], reran


def _two_candidates(monkeypatch, r, rows_first, rows_second):
    """gate.look with the two candidates' held-out rows given (no rerun): its single record."""
    return _candidates(
        monkeypatch,
        r,
        {"pulley_friction": rows_first, "sensor_lowpass": rows_second},
        {"pulley_friction": 0.6, "sensor_lowpass": 0.5},
    )[0]


def test_the_close_competitors_are_the_runner_up_and_those_explaining_half_the_best():
    """The light intruder of the own generator (density 0.4) with the positions: three shown
    effects at 0.32, 0.31 and 0.27 are all rerun; the plain rolling resistance 0.25 (0.85,
    0.53, 0.38, 0.17) has its runner-up alone (0.38 < 0.425); a runner-up that explains
    nothing is not rerun; only the first PAIR_CANDIDATES are looked at."""

    def names(shares):
        cands = [{"effect": f"e{i}", "explained": x} for i, x in enumerate(shares)]
        return [x["effect"] for x in gate.competitors(cands)]

    assert gate.CLOSE == 0.5 and gate.PAIR_CANDIDATES == 4
    assert names([0.32, 0.31, 0.27, 0.01]) == ["e1", "e2"]
    assert names([0.85, 0.53, 0.38, 0.17]) == ["e1"]
    assert names([0.9, 0.05, 0.5]) == ["e1", "e2"]  # the runner-up, however little
    assert names([0.9, 0.0, 0.0]) == [] and names([0.9]) == []
    assert names([0.4, 0.4, 0.4, 0.4, 0.4]) == ["e1", "e2", "e3"]


def test_the_candidate_is_the_one_nearer_than_each_other_and_it_must_beat_them_all(monkeypatch):
    """Three shown effects whose held-out drags lie at A, B and C, apart on features 0-2, 3-5
    and both. A recording at C (ranked third) makes the third the candidate, with position +1
    against each of the two (it beats them all: named); both reran, the record keeps both
    rivals. When the first ranked effect's drags lie at C too, the candidate (the first, ties to
    the fit packings' order) does not beat it: no margin, the binding rival named as the
    runner-up, though it beats the second."""
    F, h = 12, 4
    A, B, C = np.zeros(F), np.zeros(F), np.zeros(F)
    B[:3] = 2.0
    C[3:6] = 2.0
    jitter = np.random.default_rng(9).normal(0, 0.3, (h, F))
    jitter[:, :6] = 0.0
    rows = {k: np.tile(v, (h, 1)) + jitter for k, v in (("a", A), ("b", B), ("c", C))}
    share = {"a": 0.32, "b": 0.31, "c": 0.27}
    single, reran = _candidates(monkeypatch, C, rows, share)
    assert reran == ["a", "b", "c"] and single["effect"] == "c"
    m = single["margin"]
    assert m["passed"] and {x["runner_up"] for x in m["rivals"]} == {"a", "b"}
    assert [x["position"] for x in m["rivals"]] == pytest.approx([1.0, 1.0])
    # a recording 1/4 of the way from C to A: nearer C than A (position +0.5) and than B
    r = C + 0.25 * (A - C)
    single, _ = _candidates(monkeypatch, r, rows, share)
    assert single["effect"] == "c" and single["margin"]["runner_up"] == "a"
    assert single["margin"]["position"] == pytest.approx(0.5)
    # the first ranked effect at C as well: not told apart from the third, which it cannot beat
    same = {**rows, "a": rows["c"]}
    single, _ = _candidates(monkeypatch, C, same, share)
    m = single["margin"]
    assert single["effect"] == "a" and not m["passed"] and m["runner_up"] == "c"
    assert np.isnan(m["position"]) and {x["runner_up"]: x["passed"] for x in m["rivals"]} == {
        "b": True,
        "c": False,
    }
    # the third not close (0.12 < half of 0.32): not rerun, the second is beaten, named
    single, reran = _candidates(monkeypatch, C, same, {"a": 0.32, "b": 0.31, "c": 0.12})
    assert reran == ["a", "b"] and single["effect"] == "a" and single["margin"]["passed"]


def test_the_arbitration_reduces_to_the_axis_between_two():
    """With two rerun effects the candidate is the one the recording lies nearer on the axis
    between them (ties, not told apart, to the fit packings' order); with three, the one with
    the largest least position."""
    F, h = 6, 4
    A, B, C = np.zeros(F), np.zeros(F), np.zeros(F)
    B[0], C[1] = 2.0, 2.0
    u = np.ones(F)
    a, b, c = (np.tile(x, (h, 1)) for x in (A, B, C))
    assert (
        gate.arbitrate(gate.uncorrelated(A, u), [b, a]) == 1
        and gate.arbitrate(gate.uncorrelated(B, u), [b, a]) == 0
    )
    assert (
        gate.arbitrate(gate.uncorrelated(A, u), [a, a]) == 0
        and gate.arbitrate(gate.uncorrelated(A, u), [a]) == 0
    )
    assert gate.arbitrate(gate.uncorrelated(C, u), [a, b, c]) == 2
    # midway between A and B, nearer both than C: a tie between A and B kept in order
    assert gate.arbitrate(gate.uncorrelated((A + B) / 2, u), [c, b, a]) == 1


def test_the_candidate_is_the_one_the_recording_lies_nearer_on_the_axis_between_the_two(
    monkeypatch,
):
    """The first-ranked effect's held-out drags lie at B, the runner-up's at A: a recording at A is
    judged with the runner-up as the candidate (its position +1), a recording at B with the first;
    two not told apart keep the fit packings' order. Both are far off on features neither moves
    (a rig unlike the model): that cancels from the position."""
    F, h = 12, 4
    A, B = np.zeros(F), np.zeros(F)
    B[:3] = 2.0
    common = np.zeros(F)
    common[3:] = 3.0  # where neither candidate goes, the recording is
    jitter = np.random.default_rng(5).normal(0, 0.3, (h, F))
    jitter[:, :3] = 0.0
    at_a = _two_candidates(
        monkeypatch, A + common, np.tile(B, (h, 1)) + jitter, np.tile(A, (h, 1)) + jitter
    )
    assert at_a["effect"] == "sensor_lowpass" and at_a["margin"]["runner_up"] == "pulley_friction"
    assert at_a["margin"]["position"] == pytest.approx(1.0)
    # the three features the two differ on place it (about a third each: each feature's unit
    # carries its own inflation); the features neither moves add nothing
    lead = at_a["margin"]["pointers"]
    assert {x["feature"] for x in lead[:3]} == {"f0", "f1", "f2"}
    assert sum(x["term"] for x in lead[:3]) == pytest.approx(1.0)
    assert all(0.25 < x["term"] < 0.42 for x in lead[:3])
    assert [x["term"] for x in lead[3:]] == pytest.approx([0.0] * (len(lead) - 3), abs=1e-12)
    assert all(x["candidate"] == 0.0 and x["runner_up"] == 2.0 for x in lead[:3])
    at_b = _two_candidates(
        monkeypatch, B + common, np.tile(B, (h, 1)) + jitter, np.tile(A, (h, 1)) + jitter
    )
    assert at_b["effect"] == "pulley_friction" and at_b["margin"]["position"] == pytest.approx(1.0)
    same = _two_candidates(monkeypatch, A, np.tile(A, (h, 1)) + jitter, np.tile(A, (h, 1)) + jitter)
    assert same["effect"] == "pulley_friction" and not same["margin"]["passed"]


def test_a_noisier_runner_up_centred_on_the_recording_is_still_the_candidate(monkeypatch):
    """The runner-up's reruns scatter about the recording (a deck effect's chaotic drags), the
    first-ranked effect's lie steadily 2 units off it on three features: the runner-up is nearer
    on the axis between the two and becomes the candidate, where the mean log distance (the
    runner-up's scatter adds ~20 to each of its distances, against 12 for the other) would have
    kept the wrong one (the counter-example: the old rule)."""
    F, h = 12, 4
    A, B = np.zeros(F), np.zeros(F)
    B[:3] = 2.0
    J = np.random.default_rng(8).normal(0, 1, (h, F))
    J[:, :3] = 0.0
    J = 1.5 * (J - J.mean(axis=0)) / J[:, 3:].std(ddof=1)  # centred: the reruns' mean is A
    first, second = np.tile(B, (h, 1)), A + J
    u = np.ones(F)
    assert gate.log_distance(gate.uncorrelated(A, u), second) > gate.log_distance(
        gate.uncorrelated(A, u), first
    )  # distances: the wrong one
    single = _two_candidates(monkeypatch, A, first, second)
    assert single["effect"] == "sensor_lowpass" and single["margin"]["position"] > 1.0


def test_the_positions_terms_say_which_features_point_to_which_candidate():
    """The position is the sum of one term per feature (:meth:`gate.Metric.terms`). Two
    candidates that differ on features 0 (by 2) and 1 (by 1): a recording at the candidate on
    feature 0 and at the runner-up on feature 1 lies at (4 - 1) / 5 = +0.6; feature 0 carries
    +0.8, feature 1 -0.2, the features neither candidate moves 0, a feature missing from the
    recording NaN (outside the sum). The gate record's pointers list them largest first with
    the candidates' means."""
    F, h = 6, 4
    A, B = np.zeros(F), np.zeros(F)
    B[0], B[1] = 2.0, 1.0
    u = np.ones(F)
    a, b = np.tile(A, (h, 1)), np.tile(B, (h, 1))
    r = np.array([0.0, 1.0, 0.0, 0.0, 3.0, np.nan])
    terms = gate.uncorrelated(r, u).terms(a, b)
    assert terms[0] == pytest.approx(0.8) and terms[1] == pytest.approx(-0.2)
    assert terms[2:5] == pytest.approx([0.0, 0.0, 0.0]) and np.isnan(terms[5])
    assert gate.uncorrelated(r, u).position(a, b) == pytest.approx(0.6) == np.nansum(terms)
    p = gate.pointers([f"f{i}" for i in range(F)], gate.uncorrelated(r, u), a, b)
    assert [x["feature"] for x in p[:2]] == ["f0", "f1"] and len(p) == F - 1
    assert p[1] == {
        "feature": "f1",
        "term": pytest.approx(-0.2),
        "recording": 1.0,
        "candidate": 0.0,
        "runner_up": 1.0,
    }
    # not told apart: every term NaN, no pointer
    assert (
        np.isnan(gate.uncorrelated(r, u).terms(a, a)).all()
        and gate.pointers("abcdef", gate.uncorrelated(r, u), a, a) == []
    )


def test_features_that_move_together_count_as_one_direction():
    """The gate's metric carries the features' correlation in the baseline's LOO sample
    (:class:`gate.Metric`). Five features are one level (correlation 0.95 over 200 members:
    a mean, percentiles, windows), a sixth is independent. Candidate b lies 1 unit above a on
    each of the five and 2 units above it on the sixth; the recording is at b on the level and
    at a on the sixth. Summed as if independent, the five outvote the one: position
    (4 - 5) / 9 = -1/9, towards b. As the one direction they are, the level weighs
    5 / (1 + 4 rho) = 1.04: position (4 - 1.04) / (4 + 1.04) = 0.59, towards a, beyond the
    margin; the sixth feature carries it."""
    rng = np.random.default_rng(20261225)
    n, F = 200, 7
    level = rng.normal(size=(n, 1))
    X = np.c_[
        np.sqrt(0.95) * level + np.sqrt(0.05) * rng.normal(size=(n, 5)), rng.normal(size=(n, 2))
    ]
    loo = stats.loo_z(X, np.zeros(F))
    A, B = np.zeros(F), np.zeros(F)
    B[:5], B[5] = 1.0, 2.0
    r = A.copy()
    r[:5] = 1.0
    a, b = np.tile(A, (4, 1)), np.tile(B, (4, 1))
    assert gate.uncorrelated(r, np.ones(F)).position(a, b) == pytest.approx(-1 / 9)
    m = gate.metric(r, np.ones(F), loo)
    w = 5 / (1 + 4 * 0.95)
    assert m.position(a, b) == pytest.approx((4 - w) / (4 + w), abs=0.07)
    assert m.position(a, b) > gate.MARGIN
    terms = m.terms(a, b)
    assert terms[5] > 0.6 and abs(terms[:5].sum()) < 0.3 and terms[6] == pytest.approx(0.0)
    assert np.nansum(terms) == pytest.approx(m.position(a, b))
    # the judge and the arbitration measure with it: a is the candidate and beats b
    assert gate.arbitrate(m, [b, a]) == 1
    jitter = rng.normal(0, 0.05, (4, F))
    g = gate.judge(r, np.ones(F), np.tile(B, (4, 1)) + 2.0, a + jitter, {"b": b + jitter}, loo)
    assert g["margin"]["position"] == pytest.approx(m.position(a, b), abs=0.05)
    assert g["margin"]["position"] > gate.MARGIN and g["margin"]["significant"]


def test_the_metric_leaves_out_a_feature_missing_in_any_row_it_compares():
    """A feature missing from the recording, or from one rerun packing, stays out of every
    distance of that comparison (:meth:`gate.Metric.restrict`): the same features for all."""
    F = 4
    loo = uncorrelated_loo(12, F, 5)
    r = np.array([1.0, 0.0, 0.0, np.nan])
    X = np.zeros((4, F))
    Y = np.ones((4, F))
    Y[2, 1] = np.nan
    m = gate.metric(r, np.ones(F), loo)
    assert list(m.use) == [True, True, True, False]
    both = m.restrict(X, Y)
    assert list(both.use) == [True, False, True, False]
    u = gate.units(np.ones(F), loo)
    assert both.distances(X) == pytest.approx([(1.0 / u[0]) ** 2] * 4)
    assert both.distances(Y) == pytest.approx([(1.0 / u[2]) ** 2] * 4)
