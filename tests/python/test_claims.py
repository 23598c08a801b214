"""intruder.paper.claims: every rule passes on a world where the paper's statement holds and
fails on a counter-example (claims_world.py); the spread flag is two-sided; what the study
lacks is 'not tested', never retargeted."""
import pandas as pd
import pytest

import claims_world as W
from intruder.paper import claims as C

CHECKABLE = [c for c in C.CLAIMS if c.checkable]


def table(world=None, claims=None):
    return C.evaluate(C.Evidence(**(world or W.world())), claims).set_index("key")


@pytest.fixture(scope="module")
def paper_world():
    return table()


def test_every_statement_once_and_at_least_fifty():
    keys = [c.key for c in C.CLAIMS]
    assert len(keys) == len(set(keys))
    assert len(C.CLAIMS) >= 50
    statements = [c.statement for c in C.CLAIMS]
    assert len(statements) == len(set(statements))
    # a statement that cannot be checked says why; a checkable one has a rule and a failure
    for c in C.CLAIMS:
        assert (c.reason != "") != c.checkable
        assert not c.checkable or (c.rule is not None and c.fails_if)


def test_every_checkable_claim_has_a_counter_example():
    assert set(W.COUNTERS) == {c.key for c in CHECKABLE}


@pytest.mark.parametrize("key", [c.key for c in CHECKABLE])
def test_the_rule_reproduces_the_papers_world(paper_world, key):
    row = paper_world.loc[key]
    assert row["verdict"] == C.REPRODUCED, (key, row["ours"])
    assert row["n"] == 4


@pytest.mark.parametrize("key", [c.key for c in CHECKABLE])
def test_the_rule_fails_on_its_counter_example(key):
    claim = [c for c in C.CLAIMS if c.key == key]
    row = table(W.COUNTERS[key](W.world()), claim).loc[key]
    assert row["verdict"] == C.NOT_REPRODUCED, (key, row["ours"])


def test_uncheckable_statements_say_why(paper_world):
    cannot = paper_world[paper_world["verdict"] == C.CANNOT]
    assert len(cannot) == sum(not c.checkable for c in C.CLAIMS) >= 1
    assert (cannot["ours"].str.len() > 20).all()


def test_a_missing_case_is_not_tested_not_retargeted():
    w = W.world()
    w["drags"] = w["drags"][w["drags"]["K"] != C.K01]  # a reduced study without 0.1 kN/m
    t = table(w)
    for key in ("fmax-soft-largest-slow", "fmax-soft-smallest-fast", "fmax-order-stiff"):
        assert t.loc[key, "verdict"] == C.NOT_TESTED
        assert "0.1 kN/m" in t.loc[key, "ours"]


def test_a_denominator_within_its_spread_of_zero_is_not_tested():
    # the initial short-chain count at (32 m/s, 1 kN/m): 0 in three packings, 2 in one
    w = W.world()
    d = w["drags"]
    case = (d["K"] == C.K1) & (d["V"] == 32.0)
    d.loc[case, "short_chains_initial"] = [0.0, 0.0, 0.0, 2.0]
    t = table(w)
    for key in ("short-spike-32", "short-no-return-32"):
        assert t.loc[key, "verdict"] == C.NOT_TESTED
        assert "within its spread of 0" in t.loc[key, "ours"]


def test_events_not_resolved_in_time_are_not_tested():
    w = W.world()
    d = w["drags"]
    d.loc[d["K"] == C.K100, "events_resolved"] = 0.0  # sampled every 0.5 ms at 100 kN/m
    t = table(w)
    for key in (
        "no-stick-slip-stiff-fast",
        "rapid-stick-slip-stiff",
        "cycles-faster-stiff",
        "critical-sooner-stiff",
        "longer-sticks-softer",
    ):
        assert t.loc[key, "verdict"] == C.NOT_TESTED, key
        assert "not resolved in time" in t.loc[key, "ours"]


def test_the_spread_flag_is_two_sided():
    rule = C.band(0.4, 0.6)
    claim = C.Claim(
        "x", "s", "a ratio of about a half", lambda v: v.get(C.K1, 1.0, "m"), rule, "outside"
    )
    # a hit near its upper edge: the verdict at value + sd differs
    rows = pd.DataFrame({"K": C.K1, "V": 1.0, "packing": W.PACKINGS, "m": [0.55, 0.65, 0.50, 0.62]})
    r = C.evaluate_claim(claim, C.Evidence(drags=rows))
    assert r["verdict"] == C.REPRODUCED and r["spread"] == "spread could flip"
    # a miss near its lower edge: the verdict at value + sd differs the other way
    rows["m"] = [0.30, 0.42, 0.36, 0.33]
    r = C.evaluate_claim(claim, C.Evidence(drags=rows))
    assert r["verdict"] == C.NOT_REPRODUCED and r["spread"] == "spread could flip"
    rows["m"] = [0.50, 0.51, 0.49, 0.50]
    assert C.evaluate_claim(claim, C.Evidence(drags=rows))["spread"] == "robust"
    assert C.evaluate_claim(claim, C.Evidence(drags=rows.iloc[:1]))["spread"] == "n = 1"


def test_an_argmax_hit_can_be_flagged_by_the_spread():
    # 0.1 kN/m's max |F_intr| at 0.25 m/s: 65 +- 9 N against 60 +- 27 N at 1 kN/m
    w = W.world()
    d = w["drags"]
    slow = d["V"] == 0.25
    # (the other two stiffnesses: 55 N): a hit at the means, a miss in packings 1 and 3
    d.loc[slow & (d["K"] == C.K01), "max_intruder_force_N"] = [55.0, 75.0, 60.0, 70.0]
    d.loc[slow & (d["K"] == C.K1), "max_intruder_force_N"] = [40.0, 90.0, 35.0, 75.0]
    row = table(w).loc["fmax-soft-largest-slow"]
    assert row["verdict"] == C.REPRODUCED
    assert row["spread"] == "spread could flip"


def test_the_chosen_readings_and_the_sensitivity_table():
    # the tally uses Eq. 4 for F_intr and the energy reading of Eq. 7, nothing else
    used = " ".join(c.statement + c.fails_if for c in C.CLAIMS)
    assert "Eq. 4" in used
    for c in C.CLAIMS:
        assert c.reading == ""
    # every other reading is in the sensitivity table, with the same rules
    readings = {c.reading for c in C.SENSITIVITY}
    assert readings == {"literal", "damping", "neighbours", "dissipation"}
    w = W.world()
    d = w["drags"]
    d["w_bulk_fraction_literal"] = 2.0  # Eq. 7 taken literally: ~200 % in a quasi-static drag
    d["w_bulk_fraction_dissipation"] = d["w_bulk_fraction"]
    s = table(w, [c for c in C.SENSITIVITY if c.reading in ("literal", "dissipation")])
    assert s.loc["efficiency-80[literal]", "verdict"] == C.NOT_REPRODUCED
    assert s.loc["efficiency-80[dissipation]", "verdict"] == C.REPRODUCED


def test_tally_counts_each_statement_once(paper_world):
    t = C.tally(paper_world.reset_index())
    assert t["statements"] == len(C.CLAIMS)
    assert t[C.REPRODUCED] == len(CHECKABLE)
    assert sum(t[v] for v in C.VERDICTS) == len(C.CLAIMS)
    md = C.to_markdown(paper_world.reset_index())
    assert len(md.strip().splitlines()) == len(C.CLAIMS) + 2  # a header, its rule, a row each


def test_rules_markdown_lists_every_claim():
    md = C.rules_markdown()
    for c in C.CLAIMS:
        assert c.statement in md


def test_the_docs_rule_list_is_generated_from_the_table():
    from pathlib import Path

    doc = Path(__file__).resolve().parents[2] / "docs" / "claims_rules.md"
    assert C.rules_markdown() in doc.read_text()
