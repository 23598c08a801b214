"""intruder.claims: each rule on constructed aggregates with a known verdict."""
import pandas as pd

from intruder.paper import claims


def agg_of(rows):
    df = pd.DataFrame(rows)
    df["n"] = 1
    return df


def base(k, v, **kw):
    row = {"K": k, "V": v, "mean_tension_N": 400.0, "traverse_time_s": 1.0, "stick_slip": 0.0,
           "mean_stick_duration_s": 0.0, "mean_froude": v, "mean_solid_fraction": 0.6,
           "max_tension_N": k * v, "max_intruder_force_N": 10.0, "w_bulk_J": 1.0,
           "w_bulk_fraction": 0.8, "w_bulk_fraction_literal": 2.0,
           "short_chains_slip": 2.0, "short_chains_stick": 1.0}
    row.update(kw)
    return row


def verdicts(table):
    return dict(zip(table["claim"], table["verdict"]))


def test_mean_tension_rule():
    v = verdicts(claims.check_all(agg_of([base(1000, 0.25)])))
    key = next(c for c in v if c.startswith("mean tension"))
    assert v[key] == "reproduced"
    v = verdicts(claims.check_all(agg_of([base(1000, 0.25, mean_tension_N=700.0)])))
    assert v[key] == "not reproduced"


def test_trends_and_missing_cases():
    rows = [base(k, v) for k in (1000, 100000) for v in (0.5, 4.0)]
    v = verdicts(claims.check_all(agg_of(rows)))
    assert v["Fr rises with the drag rate"] == "reproduced"
    assert v["maximum tension rises with k"] == "reproduced"
    # 0.25 m/s and 32 m/s are not in this study
    assert next(x for c, x in v.items() if c.startswith("mean tension")) == "not tested"
    assert next(x for c, x in v.items() if "at 32 m/s is smallest" in c) == "not tested"


def test_normalised_work_rules_distinguish_the_two_readings():
    rows = [base(100000, 0.25, w_bulk_fraction=0.99), base(100000, 32, w_bulk_fraction=0.62)]
    v = verdicts(claims.check_all(agg_of(rows)))
    assert v["normalised work ≈ 100 % at (0.25 m/s, 100 kN/m) (energy reading; rule: within 0.1, partly 0.2)"] == "reproduced"
    assert v["normalised work ≈ 60 % at (32 m/s, 100 kN/m) (energy reading; rule: within 0.1, partly 0.2)"] == "reproduced"
    # 200 % is not a share of the work: the literal reading fails the claim
    assert v["normalised work ≥ 60 % everywhere (literal reading; rule: all within [0.6, 1])"] == "not reproduced"
    assert v["normalised work ≥ 60 % everywhere (energy reading; rule: all within [0.6, 1])"] == "reproduced"
    assert v["normalised work ≈ 80 % on average (literal reading; rule: 70-90 %; partly 60-95 %)"] == "not reproduced"


def test_markdown_has_one_row_per_claim():
    table = claims.check_all(agg_of([base(1000, 0.25)]))
    md = claims.to_markdown(table)
    assert md.count("\n") == len(table) + 2


def agg_n(rows, n=4):
    df = pd.DataFrame(rows)
    df["n"] = n
    return df


def verdict_and_spread(table, prefix):
    row = table[table["claim"].str.startswith(prefix)].iloc[0]
    return row["verdict"], row["spread"]


def test_at_least_thirty_claims():
    rows = [base(k, v) for k in (100, 1000, 10000, 100000) for v in (0.25, 0.5, 1, 2, 4, 8, 16, 32)]
    assert len(claims.check_all(agg_of(rows))) >= 30


def test_a_value_the_spread_could_flip_is_marked():
    # 450 N +- 100 N: 350..550 N straddles the 500 N edge of "within 25 % of 0.4 kN"
    rows = [base(1000, 0.25, mean_tension_N=450.0, mean_tension_N_sd=100.0)]
    assert verdict_and_spread(claims.check_all(agg_n(rows)), "mean tension ≈ 0.4 kN") == \
        ("reproduced", "spread could flip")
    rows = [base(1000, 0.25, mean_tension_N=400.0, mean_tension_N_sd=20.0)]
    assert verdict_and_spread(claims.check_all(agg_n(rows)), "mean tension ≈ 0.4 kN") == ("reproduced", "robust")
    assert verdict_and_spread(claims.check_all(agg_of(rows)), "mean tension ≈ 0.4 kN")[1] == "n = 1"


def test_trend_pairs_within_their_spread_are_uncertain():
    # Fr rises by 0.1 per step but with sd 1: every pair is uncertain
    rows = [base(1000, v, mean_froude=1.0 + 0.1 * i, mean_froude_sd=1.0) for i, v in enumerate((0.25, 0.5, 1, 2))]
    assert verdict_and_spread(claims.check_all(agg_n(rows)), "Fr rises with the drag rate") == \
        ("reproduced", "spread could flip")
    rows = [base(1000, v, mean_froude=1.0 + i, mean_froude_sd=0.1) for i, v in enumerate((0.25, 0.5, 1, 2))]
    assert verdict_and_spread(claims.check_all(agg_n(rows)), "Fr rises with the drag rate") == ("reproduced", "robust")


def test_argmax_counts_ties_within_the_tolerance():
    # the stiffest spring is 2 % below the largest Fr at every rate: a tie, so it counts
    rows = []
    for v in (0.5, 4.0):
        rows += [base(10000, v, mean_froude=1.00), base(100000, v, mean_froude=0.98)]
    table = claims.check_all(agg_of(rows))
    row = table[table["claim"].str.startswith("Fr is largest for the stiffest")].iloc[0]
    assert row["verdict"] == "reproduced" and "2 ties" in row["ours"]
    rows = []
    for v in (0.5, 4.0):
        rows += [base(10000, v, mean_froude=1.00), base(100000, v, mean_froude=0.80)]
    assert verdict_and_spread(claims.check_all(agg_of(rows)), "Fr is largest for the stiffest")[0] == "not reproduced"


def test_normalised_work_near_100_percent_is_not_the_papers_80():
    rows = [base(k, v, w_bulk_fraction=0.99) for k in (1000, 100000) for v in (0.25, 32)]
    v = verdicts(claims.check_all(agg_of(rows)))
    assert v["normalised work ≈ 80 % on average (energy reading; rule: 70-90 %; partly 60-95 %)"] == "not reproduced"
    rows = [base(k, v, w_bulk_fraction=0.93) for k in (1000, 100000) for v in (0.25, 32)]
    v = verdicts(claims.check_all(agg_of(rows)))
    assert v["normalised work ≈ 80 % on average (energy reading; rule: 70-90 %; partly 60-95 %)"] == "partly"


def test_f_intr_readings_against_fig_6b():
    # Eq. 4 balances T (share ~1); a dashpot reading that is 5 % of T at slow rates and
    # 40 % at 32 m/s reproduces the three statements of Fig. 6b
    rows = [base(1000, 0.25, share_eq4=1.0, share_damping=0.05), base(100000, 0.25, share_eq4=1.0, share_damping=0.02),
            base(1000, 32, share_eq4=1.0, share_damping=0.4)]
    v = verdicts(claims.check_all(agg_of(rows)))
    eq4 = {c: x for c, x in v.items() if "Eq. 4 (the full contact sum)" in c}
    damp = {c: x for c, x in v.items() if c.startswith("F_intr as its dashpot part")}
    assert sorted(eq4.values()) == ["not reproduced", "not reproduced", "not reproduced"]
    assert sorted(damp.values()) == ["reproduced"] * 3


def test_fig3_peaks_and_their_decay():
    import numpy as np
    x = np.linspace(0.1, 0.9, 801)
    t = 10 + sum(h * np.exp(-((x - c) / 0.005) ** 2) for c, h in zip((0.2, 0.35, 0.5, 0.65, 0.8), (100, 90, 60, 40, 30)))
    series = pd.DataFrame({"intruder_x_m": x, "tension_N": t})
    p = claims.fig3_peaks(series)
    assert p["peaks"] == 5 and p["slope_N_per_m"] < 0
    table = claims.check_all(agg_of([base(1000, 0.25)]), calibration=series)
    assert verdict_and_spread(table, "calibration drag: the peaks decay")[0] == "reproduced"
