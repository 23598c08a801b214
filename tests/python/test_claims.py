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
    assert v["normalised work >= 60 % everywhere (literal reading; rule: all within [0.6, 1])"] == "not reproduced"
    assert v["normalised work >= 60 % everywhere (energy reading; rule: all within [0.6, 1])"] == "reproduced"
    assert v["normalised work ≈ 80 % on average (literal reading; rule: 70-90 %)"] == "not reproduced"


def test_markdown_has_one_row_per_claim():
    table = claims.check_all(agg_of([base(1000, 0.25)]))
    md = claims.to_markdown(table)
    assert md.count("\n") == len(table) + 2
