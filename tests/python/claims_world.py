"""A synthetic study in which every statement of the paper holds, and for each claim a
counter-example: the same study changed so that that statement fails.

The world is not physics: it is the paper's statements written as numbers (4 packings of
Table 2's 32 cases, each packing a little off the case value so that the spread is finite),
the claims' rules being what is tested. :data:`COUNTERS` maps every checkable claim's key to a
function that breaks it; tests/python/test_claims.py runs both through intruder.paper.claims.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from intruder.paper.claims import K01, K1, K10, K100, RATES, STIFFNESSES

PACKINGS = ["p00", "p01", "p02", "p03"]
RANK = {K01: 0, K1: 1, K10: 2, K100: 3}


def case_values(k: float, v: float) -> dict:
    """Every measure of case (k, v) as the paper states it."""
    r = RANK.get(k, 3)
    slow = v <= 1
    lv = math.log2(v / 0.25)  # 0 .. 7
    fr_k = (1.0, 0.98, 0.99, 1.0)[r] if slow else (0.3, 0.5, 0.9, 1.0)[r]
    fr = v / 2.2 * fr_k * (1.01 if k > K100 else 1.0)
    phi = (0.60 if v <= 2 else 0.60 - 0.012 * math.log2(v / 2)) - 0.001 * r
    frac = 0.95 - (0.2, 0.25, 0.3, 0.33)[r] * lv / 7
    stick = slow and True
    return {
        "mean_tension_N": 400.0 if (k, v) != (K100, 0.25) else 380.0,
        "max_tension_N": (100.0 + 50 * r) * (1 + v),
        "max_intruder_force_N": (60.0, 50.0, 40.0, 30.0)[r] + (5.0, 20.0, 60.0, 100.0)[r] * v,
        "traverse_time_s": 0.16 / v * (40.0, 20.0, 12.0, 10.0)[r],
        "mean_froude": fr,
        "mean_intruder_speed_m_s": v * (1.0 if slow else (0.4, 0.5, 0.9, 1.0)[r]),
        "mean_solid_fraction": phi,
        "w_bulk_J": (1.0 if slow else 2.0**lv) * (1.0 + (0.01 * r if slow else 0.5 * r)),
        "w_bulk_fraction": frac,
        "events_resolved": 1.0,
        "stick_slip": 1.0 if stick else 0.0,
        "stick_fraction": (0.6, 0.5, 0.3, 0.15)[r] if slow else 0.0,
        "mean_stick_duration_s": (0.1, 0.05, 0.01, 0.002)[r] if slow else 0.0,
        "rise_r2": 0.995 if v < 32 else 0.9,
        "rise_curvature": 1.0 if v < 32 else 0.5,
        "first_drop_fraction": 0.3,
        "critical_time_s": 400.0
        / (k * v),  # T_c / (K V): the tension reached while the intruder is held
        "peak_rate_per_s": (2.0, 10.0, 100.0, 1000.0)[r],
        "large_peak_decay": 1.0,
        "corr_tension_fsf": 0.8,
        "share_eq4": {(K1, 0.25): 0.2, (K100, 0.25): 0.05, (K1, 32.0): 0.6}.get((k, v), 0.3),
        "dynamic_share": 0.7,
        "short_chains_window_mean": 10.0 if (k, v) == (K1, 32.0) else 5.0,
        "short_chains_window_max": 15.0 if k < K100 else 7.5,
        "short_chains_initial": 5.0,
        "short_chains_early_peak": 20.0,
        "short_chains_slip": 6.0,
        "short_chains_stick": 4.0,
        "mean_long_chains": 1.8 if (k, v) == (K100, 0.25) else 2.0,
        "long_chains_slip": 2.0,
        "long_chains_stick": 2.0,
    }


def drags(extra_cases=((1e6, 1.0), (1e6, 8.0), (1e6, 32.0))) -> pd.DataFrame:
    rows = []
    cases = [(k, v) for k in STIFFNESSES for v in RATES] + list(extra_cases)
    for i, p in enumerate(PACKINGS):
        off = 1 + 0.004 * (i - 1.5)  # the packings' spread: +-0.6 %
        for k, v in cases:
            vals = case_values(k, v)
            row = {
                key: (x * off if key not in ("events_resolved", "stick_slip") else x)
                for key, x in vals.items()
            }
            rows.append({"K": k, "V": v, "packing": p, **row})
    return pd.DataFrame(rows)


def packings() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "packing": PACKINGS,
            "vertical_stress_at_intruder_Pa": [8000.0, 8050, 7950, 8010],
            "grains": [7500.0, 7520, 7480, 7510],
            "solid_fraction_window": [0.650, 0.648, 0.652, 0.649],
        }
    )


def calibration() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "packing": PACKINGS,
            "large_peak_count": [5.0, 6, 4, 5],
            "large_peak_decay": [0.60, 0.62, 0.58, 0.61],
        }
    )


def calibration_packings() -> pd.DataFrame:
    return pd.DataFrame(
        {"packing": PACKINGS, "vertical_stress_at_intruder_Pa": [2100.0, 2120, 2080, 2090]}
    )


def figure5() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "packing": PACKINGS,
            "front_share_rest": [0.50, 0.48, 0.52, 0.50],
            "front_share_moving": [0.80, 0.82, 0.78, 0.80],
            "max_chain_force_N": [1000.0, 1100, 950, 1020],
        }
    )


def world() -> dict:
    return {
        "drags": drags(),
        "packings": packings(),
        "calibration": calibration(),
        "calibration_packings": calibration_packings(),
        "figure5": figure5(),
    }


def _set(df, col, value, where=None):
    df = df.copy()
    mask = np.ones(len(df), bool) if where is None else where(df)
    df.loc[mask, col] = value(df[mask]) if callable(value) else value
    return df


def _case(k, v):
    return lambda d: (d["K"] == k) & (d["V"] == v)


def _d(col, value, where=None):
    """A counter-example changing the drags' `col`."""
    return lambda w: {**w, "drags": _set(w["drags"], col, value, where)}


def _t(table, col, value):
    return lambda w: {**w, table: _set(w[table], col, value)}


def _rates(vs, ks=STIFFNESSES):
    return lambda d: d["V"].isin(vs) & d["K"].isin(ks)


SLOW, FAST = (0.25, 0.5, 1.0), (2.0, 4.0, 8.0, 16.0, 32.0)

#: for every checkable claim, a change of the world that makes its statement false
COUNTERS = {
    "setup-stress-parametric": _t("packings", "vertical_stress_at_intruder_Pa", 5000.0),
    "setup-stress-calibration": _t(
        "calibration_packings", "vertical_stress_at_intruder_Pa", 4000.0
    ),
    "setup-grains": _t("packings", "grains", 27546.0),
    "setup-initial-phi": _t("packings", "solid_fraction_window", 0.598),
    "calibration-peaks": _t("calibration", "large_peak_count", 0.0),
    "calibration-decay": _t("calibration", "large_peak_decay", 1.05),
    "no-segregation-8kPa": _d("large_peak_decay", 0.5),
    "rise-linear-soft": _d("rise_r2", 0.7, _case(K1, 0.25)),
    "first-slip-soft": _d("first_drop_fraction", 0.005, _case(K1, 0.25)),
    "mean-tension-soft": _d("mean_tension_N", 25.0, _case(K1, 0.25)),
    "stick-slip-soft": _d("stick_slip", 0.0, _case(K1, 0.25)),
    "rise-linear-stiff": _d("rise_r2", 0.7, _case(K100, 0.25)),
    "critical-sooner-stiff": _d(
        "critical_time_s", lambda d: d["critical_time_s"] * 1000, _case(K100, 0.25)
    ),
    "mean-tension-similar": _d("mean_tension_N", 1200.0, _case(K100, 0.25)),
    "cycles-faster-stiff": _d("peak_rate_per_s", 5.0, _case(K100, 0.25)),
    "stick-less-apparent-stiff": _d("stick_fraction", 0.7, _case(K100, 0.25)),
    "traverse-half": _d("traverse_time_s", lambda d: d["traverse_time_s"] * 1.8, _case(K100, 0.25)),
    "strain-hardening-32": _d("rise_curvature", 1.4, _case(K1, 32.0)),
    "no-stick-slip-32": _d("stick_slip", 1.0, _rates((32.0,))),
    "fsf-follows-tension": _d("corr_tension_fsf", 0.05),
    "fintr-small-soft": _d("share_eq4", 1.0, _case(K1, 0.25)),
    "fintr-negligible-stiff": _d("share_eq4", 1.0, _case(K100, 0.25)),
    "fintr-higher-fast": _d("share_eq4", 0.2, _case(K1, 32.0)),
    "fintr-collisional": _d("dynamic_share", 0.01),
    "short-outnumber-long": _d("mean_long_chains", 9.0),
    "short-spike-slips": _d("short_chains_slip", 3.0, _case(K1, 0.25)),
    "long-steady-slips": _d("long_chains_slip", 4.0, _case(K1, 0.25)),
    "no-short-peaks-stiff": _d("short_chains_window_max", 20.0, _case(K100, 0.25)),
    "fewer-long-stiff": _d("mean_long_chains", 2.6, _case(K100, 0.25)),
    "short-spike-32": _d("short_chains_early_peak", 5.0, _case(K1, 32.0)),
    "short-no-return-32": _d("short_chains_window_mean", 5.0, _case(K1, 32.0)),
    "fig5-chains-rest": _t("figure5", "front_share_rest", 0.95),
    "fig5-chains-moving": _t("figure5", "front_share_moving", 0.45),
    "fig5-timing": _d("traverse_time_s", 0.031, _case(K1, 8.0)),
    "fig5-force-scale": _t("figure5", "max_chain_force_N", 80.0),
    "longer-sticks-softer": _d(
        "mean_stick_duration_s", lambda d: 0.001 * d["K"] / 100, _rates(SLOW)
    ),
    "longer-traverse-softer": _d("traverse_time_s", lambda d: 0.16 / d["V"] * np.log10(d["K"])),
    "stick-slip-prominent-soft": _d(
        "stick_fraction", lambda d: 0.1 * np.log10(d["K"]), _rates(SLOW)
    ),
    "rapid-stick-slip-stiff": _d("stick_slip", 0.0, _case(K100, 0.25)),
    "no-stick-slip-stiff-fast": _d("stick_slip", 1.0, _rates(FAST, (K10, K100))),
    "soft-slow-stick-slip": _d("stick_slip", 0.0, _rates(SLOW, (K01, K1))),
    "fr-rises-rate": _d("mean_froude", lambda d: 1.0 / d["V"]),
    "fr-max-stiffest": _d("mean_froude", lambda d: d["mean_froude"] * 0.5, _rates(RATES, (K100,))),
    "fr-k-weak-slow-strong-fast": _d(
        "mean_froude", lambda d: d["V"] / 2.2 * (1 + 0.5 * np.log10(d["K"]))
    ),
    "speed-matches-slow": _d("mean_intruder_speed_m_s", lambda d: 0.5 * d["V"], _rates(SLOW)),
    "speed-lags-fast-soft": _d(
        "mean_intruder_speed_m_s", lambda d: d["V"], _rates((8.0, 16.0, 32.0), (K01, K1))
    ),
    "phi-0.6-slow": _d("mean_solid_fraction", 0.5, _case(K1, 0.5)),
    "phi-falls-fr": _d("mean_solid_fraction", lambda d: 0.55 + 0.002 * d["V"]),
    "phi-lower-fr5": _d("mean_solid_fraction", 0.6),
    "phi-rate-not-k": _d(
        "mean_solid_fraction", lambda d: 0.6 - 0.01 * np.log10(d["K"]) - 1e-4 * d["V"]
    ),
    "k-beyond-100": _d("mean_froude", lambda d: d["mean_froude"] * 1.5, _rates(RATES, (1e6,))),
    "tmax-rises-rate": _d("max_tension_N", lambda d: 1000.0 / d["V"]),
    "tmax-rises-k": _d("max_tension_N", lambda d: 1e5 / d["K"]),
    "fmax-rises-rate": _d("max_intruder_force_N", lambda d: 500.0 / d["V"]),
    "fmax-range-rises-k": _d("max_intruder_force_N", lambda d: 50 + 1e3 / d["K"] * d["V"]),
    "fmax-soft-largest-slow": _d("max_intruder_force_N", 10.0, _case(K01, 0.25)),
    "fmax-soft-smallest-fast": _d("max_intruder_force_N", 9000.0, _case(K01, 32.0)),
    "fmax-linear": _d("max_intruder_force_N", lambda d: 10.0 * np.exp(d["V"] / 4)),
    "fmax-order-stiff": _d(
        "max_intruder_force_N", lambda d: d["max_intruder_force_N"] * 0.1, _case(K100, 32.0)
    ),
    "fmax-rises-k-fast": _d(
        "max_intruder_force_N", lambda d: 1e5 / d["K"], _rates((8.0, 16.0, 32.0))
    ),
    "softer-lower-extremes": _d("max_tension_N", lambda d: 1e5 / d["K"] * (1 + d["V"])),
    "wbulk-flat-slow": _d("w_bulk_J", lambda d: np.log10(d["K"]), _rates(SLOW)),
    "wbulk-rises-fast": _d("w_bulk_J", lambda d: 100.0 / d["V"], _rates(FAST)),
    "wbulk-diverges-fast": _d("w_bulk_J", lambda d: 2.0 ** np.log2(d["V"] / 0.25), _rates(FAST)),
    "stiff-dissipates-more": _d(
        "w_bulk_J", lambda d: 2.0 ** np.log2(d["V"] / 0.25) * (1 + 1e3 / d["K"]), _rates(FAST)
    ),
    "efficiency-80": _d(
        "w_bulk_fraction", lambda d: 0.99 + 0 * d["V"] + 0.001 * np.log2(32 / d["V"])
    ),
    "efficiency-60-everywhere": _d("w_bulk_fraction", 0.4, _case(K10, 16.0)),
    "efficiency-uniform": _d("w_bulk_fraction", lambda d: np.where(d["V"] > 4, 0.3, 0.99)),
    "efficiency-falls-rate": _d("w_bulk_fraction", lambda d: 0.6 + 0.01 * d["V"]),
    "efficiency-stiff-100-to-60": _d("w_bulk_fraction", 0.85, _rates(RATES, (K100,))),
    "efficiency-ranges": _d("w_bulk_fraction", lambda d: 0.9 - 0.01 * np.log2(d["V"] / 0.25)),
    "reduction-factor-0.4": _d("w_bulk_fraction", 0.98, _rates((32.0,))),
}
