"""benchmarks/gate_spread.py: the position's jackknife spread and the held-out packings a lead
needs, on numbers worked by hand."""
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from intruder.diagnosis import gate, stats

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location(
    "gate_spread", REPO / "benchmarks" / "gate_spread.py"
)
gs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gs)


def test_the_packings_a_lead_needs_are_where_its_grown_t_first_passes_the_bar():
    # t 2.21 on 8 packings at 0.028 (bar 2.29): at n the t is 2.21 sqrt(n / 8); it first passes
    # at 9 packings (2.344 against 2.233), not at 8
    assert 2.21 < stats.t_critical(0.028, 7)
    assert 2.21 * math.sqrt(9 / 8) > stats.t_critical(0.028, 8)
    assert gs.needed(2.21, 8, 0.028) == "9"
    assert gs.needed(4.0, 8, 0.028) == "5"  # past the bar with fewer: 3.16 against 2.67 at 5
    assert gs.needed(-1.2, 4, 0.028) == "-" and gs.needed(float("nan"), 4, 0.028) == "-"
    assert gs.needed(0.01, 8, 0.028) == f"> {gs.MAX_PACKINGS}"


def test_the_jackknife_of_the_position_measures_its_spread_over_draws_of_the_packings():
    """Candidates that differ on two features (by 2 and 1), each rerun on 8 packings with
    scatter 0.3, and a recording a quarter of the way from the candidate to the competitor:
    the position is 0.5, and over 1000 draws of the packings its sd is what the jackknife of
    one draw reports, on average (within 15 %; measured 4 % apart). Reruns without scatter
    give the position exactly, with spread 0."""
    rng = np.random.default_rng(20261225)
    r, u = np.array([0.5, 0.25, 0.0]), np.ones(3)
    m = gate.uncorrelated(r, u)
    other = np.array([2.0, 1.0, 0.0])
    draws = [
        gs.jackknife(m, rng.normal(0, 0.3, (8, 3)), other + rng.normal(0, 0.3, (8, 3)))
        for _ in range(1000)
    ]
    pos, se = np.array(draws).T
    assert np.mean(pos) == pytest.approx(0.5, abs=0.02)
    assert np.mean(se) == pytest.approx(np.std(pos), rel=0.15)
    a = np.zeros((8, 3))
    s0, se0 = gs.jackknife(m, a, np.tile(other, (8, 1)))
    assert s0 == pytest.approx(0.5) == m.position(a, np.tile(other, (8, 1)))
    assert se0 == pytest.approx(0.0, abs=1e-12)


def test_a_recording_the_gate_never_judged_fills_every_column():
    """A diagnosis that ends before the gate (no mismatch) has no call to measure: its row
    says so in each of the table's columns."""
    row = gs.rows_of("null_0", "none", [], {"diagnosis": "none", "gate": None})
    assert len(row) == 1 and len(row[0]) == len(gs.COLUMNS) == 14
    assert row[0][:4] == ["null_0", "none", "none", "-"] and set(row[0][4:]) == {"-"}
