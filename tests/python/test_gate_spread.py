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


def test_the_jackknife_of_the_position_is_its_leave_one_out_spread():
    """One feature, the candidate's reruns at 0 and the competitor's at 2 + e_p: the position
    of a recording at 0.5 is (|r - b|^2 - |r - a|^2) / sep, and its jackknife sd is
    sqrt((h - 1) / h sum (s_(i) - mean)^2) over the leave-one-out positions."""
    e = np.array([0.3, -0.2, 0.1, -0.4, 0.2])
    a = np.zeros((5, 1))
    b = (2.0 + e)[:, None]
    r, u = np.array([0.5]), np.ones(1)
    s, se = gs.jackknife(r, a, b, u)
    assert s == pytest.approx(gate.position(r, a, b, u))
    loo = [gate.position(r, np.delete(a, i, 0), np.delete(b, i, 0), u) for i in range(5)]
    assert se == pytest.approx(math.sqrt(4 / 5 * np.sum((np.array(loo) - np.mean(loo)) ** 2)))
    assert 0 < se < 0.5
    # the same reruns on every packing: the position is exact, its spread 0
    s0, se0 = gs.jackknife(np.array([0.5]), a, np.full((5, 1), 2.0), u)
    assert s0 == pytest.approx(0.5) and se0 == pytest.approx(0.0, abs=1e-12)
