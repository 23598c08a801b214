"""settle.in's tapping (`-var taps N`): a settled bed shaken vertically packs denser.

A bed poured and settled without friction sits near random close packing; one sine cycle of the
base's acceleration at 3 g per tap lifts it off the base for part of the cycle and lets it fall
back into a denser arrangement (Knight et al. 1995; the paper bed's packing 0: 0.6366 untapped,
0.6432 after 150 taps in Fig. 2b's window, docs/reconciliation.md). Checked on a small box of
25 mm grains: the same pour (same seeds) with and without 20 taps.
"""
from __future__ import annotations

import pytest

from intruder.stage import run_stage
from intruder.study.runner import DENSE_BED

pytestmark = [pytest.mark.driver, pytest.mark.slow]

# the paper bed's pour and settle (the runner's DENSE_BED: 25 mm grains, frictionless fill) in
# a small box: 8 x 8 diameters, 0.15 m of cover
BED = {
    **DENSE_BED,
    "setup": "parametric",
    "n_cells_x": 8,
    "n_cells_y": 8,
    "y_start": 4,
    "cover": 0.15,
}


def settle(out, **variables) -> dict:
    meta = run_stage("settle", out, {**BED, **variables}, timeout=900)
    assert meta["status"] == "ok", meta.get("error")
    return meta["summary"]


def test_twenty_taps_pack_the_bed_denser(tmp_path):
    plain = settle(tmp_path / "plain")
    tapped = settle(tmp_path / "tapped", taps=20)
    assert plain["taps"] == 0 and tapped["taps"] == 20
    assert tapped["grains"] == plain["grains"]
    # measured on three pours of this box: +0.0078, +0.0086, +0.0094 in the window
    assert tapped["solid_fraction_window"] >= plain["solid_fraction_window"] + 0.004
    # the same grains in a lower bed (measured: 1.2-4.3 mm lower under 0.15 m of cover)
    assert tapped["free_surface_m"] <= plain["free_surface_m"] - 0.001
    # the taps' own time (20 x (0.05 s + 0.05 s rest)) is part of the settle
    assert tapped["settle_time_s"] >= plain["settle_time_s"] + 20 * 0.1
    # the same grains above the intruder: the same weight per area at its depth (measured
    # within 0.6-1.4 %)
    assert tapped["vertical_stress_at_intruder_Pa"] == pytest.approx(
        plain["vertical_stress_at_intruder_Pa"], rel=0.03
    )
