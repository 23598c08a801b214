"""Stage 5 of the diagnosis: each effect's predicted shift of the features (its fingerprint),
the fit of one effect, and the fit of two effects at once.

A fingerprint is a table [(u, shift)] of feature shifts at fit coordinates u
(:func:`intruder.diagnosis.effects.fit_coordinate`; u = 0 is the effect absent, shift 0):
deck effects from paired drags on the fingerprint packings (common random numbers, so the
packing-to-packing scatter largely cancels in the difference), chain effects from the baseline
traces passed through the effect. Between the points the shift is interpolated linearly in u,
beyond them extrapolated linearly.

The fit minimises chi2(u) = sum over features ((r - mean - shift(u)) / sd)^2 on the effect's
prior range; ``explained`` = 1 - chi2(fit) / chi2(absent). A pair is fitted the same way on a
two-dimensional grid with the two shifts added (the effects act on different parts of the
chain or the bed, so to first order their shifts add; the held-out rerun of the pair, in the
gate, runs both together and so checks the approximation).
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import optimize

from . import effects as fx

GRID_1D = 401
GRID_2D = 61
CHAIN_POINTS = 10  # fit coordinates at which a chain effect's shift is tabulated


def interp_shift(table: list[tuple[float, np.ndarray]], u: float) -> np.ndarray:
    """The shift vector at coordinate u: linear between the table's points (with u = 0,
    shift 0 added), extrapolated linearly past the outermost ones; NaN entries -> 0."""
    pts = sorted([(0.0, None)] + list(table), key=lambda p: p[0])
    us = np.array([p[0] for p in pts])
    F = len(table[0][1])
    Y = np.array([np.zeros(F) if p[1] is None else np.nan_to_num(p[1]) for p in pts])
    if u <= us[0]:
        i, j = 0, 1
    elif u >= us[-1]:
        i, j = len(us) - 2, len(us) - 1
    else:
        j = int(np.searchsorted(us, u))
        i = j - 1
    w = (u - us[i]) / (us[j] - us[i]) if us[j] != us[i] else 0.0
    return Y[i] + w * (Y[j] - Y[i])


def chi2(r: np.ndarray, mu: np.ndarray, sd: np.ndarray) -> float:
    ok = np.isfinite(r) & np.isfinite(mu) & np.isfinite(sd)
    return float(np.sum(((r[ok] - mu[ok]) / sd[ok]) ** 2))


def prior_coordinates(e: fx.Effect) -> tuple[float, float]:
    lo, hi = (fx.fit_coordinate(e, v) for v in e.prior)
    return min(lo, hi), max(lo, hi)


def chain_table(e: fx.Effect, shift_at) -> list[tuple[float, np.ndarray]]:
    """A chain effect's shift tabulated at CHAIN_POINTS coordinates across its prior;
    shift_at(value) -> shift vector."""
    lo, hi = prior_coordinates(e)
    # geometric where the prior's coordinate is bounded away from 0 (the low-pass: 1/f_c)
    us = np.geomspace(lo, hi, CHAIN_POINTS) if lo > 0 else np.linspace(lo, hi, CHAIN_POINTS + 1)[1:]
    return [(float(u), shift_at(fx.from_coordinate(e, float(u)))) for u in us]


def fit_single(e: fx.Effect, r: np.ndarray, mean: np.ndarray, sd: np.ndarray,
               table: list[tuple[float, np.ndarray]], exact=None) -> dict:
    """The best coordinate of one effect. `exact(value) -> mean vector`, when given (chain
    effects), refines the tabulated minimum with the effect applied exactly."""
    lo, hi = prior_coordinates(e)
    chi0 = chi2(r, mean, sd)
    grid = np.array([lo]) if lo == hi else np.linspace(lo, hi, GRID_1D)
    chi = np.array([chi2(r, mean + interp_shift(table, u), sd) for u in grid])
    i = int(np.argmin(chi))
    if exact is not None and len(grid) > 1:
        # refine with the effect applied exactly, between the table points around the minimum
        knots = np.array(sorted({0.0, lo, hi, *[u for u, _ in table]}))
        j = int(np.searchsorted(knots, grid[i]))
        a, b = knots[max(j - 1, 0)], knots[min(j + 1, len(knots) - 1)]
        res = optimize.minimize_scalar(lambda u: chi2(r, exact(fx.from_coordinate(e, u)), sd),
                                       bounds=(max(a, lo), min(b, hi)), method="bounded",
                                       options={"xatol": 1e-4 * (hi - lo)})
        grid = np.append(grid, res.x)
        chi = np.append(chi, res.fun)
        order = np.argsort(grid, kind="stable")
        grid, chi = grid[order], chi[order]
        i = int(np.argmin(chi))
    u_best, chi_best = float(grid[i]), float(chi[i])
    # indicative uncertainty: chi2 <= chi2_min + delta, delta = max(1, reduced chi2)
    delta = max(1.0, chi_best / max(len(r) - 1, 1))
    within = grid[chi <= chi_best + delta]
    u_lo, u_hi = float(within.min()), float(within.max())
    value = fx.from_coordinate(e, u_best)
    entry = {"effect": e.name, "kind": e.kind, "value": value, "coordinate": u_best,
             "evidence": {"chi2_absent": chi0, "chi2_fitted": chi_best, "delta_chi2": chi0 - chi_best,
                          "n_parameters": 0 if lo == hi else 1},
             "explained": float(1 - chi_best / chi0) if chi0 > 0 else 0.0, "parameters": {}}
    if e.parameter:
        v_lo, v_hi = sorted([fx.from_coordinate(e, u_lo), fx.from_coordinate(e, u_hi)])
        entry["parameters"] = {e.parameter: {
            "value": value, "low": v_lo, "high": v_hi, "sd": 0.5 * (v_hi - v_lo), "unit": e.unit,
            "at_prior_edge": bool(len(grid) > 1 and (u_best <= grid[0] or u_best >= grid[-1]))}}
    return entry


def _pair_grid(r, mean, sd, t1, t2, g1, g2):
    s1 = np.array([interp_shift(t1, u) for u in g1])
    s2 = np.array([interp_shift(t2, u) for u in g2])
    ok = np.isfinite(r) & np.isfinite(mean) & np.isfinite(sd)
    sd = np.where(ok, sd, 1.0)
    resid = np.where(ok, r - mean, 0.0) / sd
    a, b = np.where(ok, s1 / sd, 0.0), np.where(ok, s2 / sd, 0.0)
    # chi2[i, j] = sum_f (resid - s1[i]/sd - s2[j]/sd)^2 over the finite features
    return ((resid[None, None, :] - a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)


def fit_pair(e1: fx.Effect, e2: fx.Effect, r: np.ndarray, mean: np.ndarray, sd: np.ndarray,
             t1: list, t2: list) -> dict:
    """Two effects at once, shifts added: a GRID_2D x GRID_2D grid of their coordinates, then
    the same grid again over the neighbouring cells of its minimum."""
    def axis(e):
        lo, hi = prior_coordinates(e)
        return np.linspace(lo, hi, GRID_2D) if e.parameter else np.array([lo])
    g1, g2 = axis(e1), axis(e2)
    for _ in range(2):
        chi = _pair_grid(r, mean, sd, t1, t2, g1, g2)
        i, j = np.unravel_index(int(np.argmin(chi)), chi.shape)
        u1, u2, c = float(g1[i]), float(g2[j]), float(chi[i, j])
        if len(g1) > 1:
            g1 = np.linspace(g1[max(i - 1, 0)], g1[min(i + 1, len(g1) - 1)], GRID_2D)
        if len(g2) > 1:
            g2 = np.linspace(g2[max(j - 1, 0)], g2[min(j + 1, len(g2) - 1)], GRID_2D)
    chi0 = chi2(r, mean, sd)
    v1, v2 = fx.from_coordinate(e1, u1), fx.from_coordinate(e2, u2)
    return {"effects": [e1.name, e2.name], "values": [v1, v2],
            "evidence": {"chi2_absent": chi0, "chi2_fitted": c},
            "explained": float(1 - c / chi0) if chi0 > 0 else 0.0}


def refine_pair(pair: dict, r: np.ndarray, sd: np.ndarray, mean_at) -> dict:
    """Refine a pair's grid fit with `mean_at(v1, v2) -> mean vector` (the chain effects applied
    exactly; additive shifts are only a first-order guess when effects interact, e.g. a gain
    and a low-pass commute, but a gain's shift of a low-passed drop is not its shift of a
    sharp one): bounded Nelder-Mead in the fit coordinates from the grid's minimum."""
    e1, e2 = (fx.EFFECTS[n] for n in pair["effects"])
    b1, b2 = prior_coordinates(e1), prior_coordinates(e2)
    x0 = [fx.fit_coordinate(e1, pair["values"][0]), fx.fit_coordinate(e2, pair["values"][1])]

    def objective(u):
        return chi2(r, mean_at(fx.from_coordinate(e1, u[0]), fx.from_coordinate(e2, u[1])), sd)

    c0 = objective(x0)
    res = optimize.minimize(objective, x0, method="Nelder-Mead", bounds=[b1, b2],
                            options={"xatol": 1e-3 * max(b1[1] - b1[0], b2[1] - b2[0], 1e-9),
                                     "fatol": 1e-3 * max(c0, 1.0), "maxfev": 80})
    if res.fun < c0:
        chi0 = pair["evidence"]["chi2_absent"]
        pair = {**pair, "values": [fx.from_coordinate(e1, float(res.x[0])), fx.from_coordinate(e2, float(res.x[1]))],
                "evidence": {**pair["evidence"], "chi2_fitted": float(res.fun)},
                "explained": float(1 - res.fun / chi0) if chi0 > 0 else 0.0}
    return pair


def fit_pairs(candidates: list[fx.Effect], r, mean, sd, tables: dict) -> list[dict]:
    """Every pair of `candidates` (the top single effects), best first."""
    out = [fit_pair(a, b, r, mean, sd, tables[a.name], tables[b.name])
           for a, b in itertools.combinations(candidates, 2)]
    return sorted(out, key=lambda p: p["explained"], reverse=True)


def k_chain(e: fx.Effect, value: float, base_k: float) -> dict:
    """For chain_compliance: the chain's own stiffness K_chain = K / value."""
    if e.name == "chain_compliance" and value > 0 and math.isfinite(value):
        return {"K_chain_N_per_m": {"value": base_k / value, "unit": "N/m"}}
    return {}
