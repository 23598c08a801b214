"""The fit: each effect's predicted shift of the features (its fingerprint),
the fit of one effect, and the fit of two effects at once.

A fingerprint is a table [(u, shift)] of feature shifts at fit coordinates u
(:func:`intruder.diagnosis.effects.fit_coordinate`; u = 0 is the effect absent, shift 0):
deck effects from paired drags on the fingerprint packings (common random numbers, so the
packing-to-packing scatter largely cancels in the difference), chain effects from the baseline
traces passed through the effect. Between the points the shift is interpolated by quadratics
in u (:func:`interp_shift`), beyond them extrapolated linearly.

The fit minimises chi2(u) = sum over features ((r - mean - shift(u)) / sd)^2 on the effect's
prior range; ``explained`` = 1 - chi2(fit) / chi2(absent). A pair is fitted the same way on a
two-dimensional grid with the two shifts added (the effects act on different parts of the
chain or the bed, so to first order their shifts add; the held-out rerun of the pair, in the
gate, runs both together and so checks the approximation).

A fitted parameter carries two uncertainties, both reported:

- the recording's own scatter (the recording is one packing): ``sd_packing``, the sd of the
  fits of the fit packings themselves taken as recordings (each one with the fitted effect, a
  chain effect applied exactly, a deck effect's fitted shift added; against the mean of the
  others; :func:`packing_spread`). Its features move together
  (a stronger packing raises every force statistic), which the chi2 interval, ``sd_chi2`` =
  half the width of chi2 <= chi2_min + max(1, reduced chi2), takes as independent; sd_chi2 is
  kept beside it, and used when the packings are too few;
- ``sd_fingerprint``: the spread that the table's own sampling noise gives the fit. A deck
  effect's shift is a mean of paired differences over FINGERPRINT_PACKINGS (3) packings, and
  stick-slip drags decorrelate, so each point of the table carries a sampling noise as large
  as the recording's deviation itself, correlated across features (a packing whose intruder
  surfaces early moves a dozen features at once) and across the points (measured on the same
  packings). :func:`fingerprint_spread` draws tables with that noise, its covariance taken
  from the packings' own rows, and refits each on the grid; half the 16-84 % range of the
  refitted values is the spread. A chain effect's table is a mean over the fit packings, with
  the same treatment.

A third, ``sd_measurement``, is the recording's own measurement error carried through the fit
(:func:`measurement_spread`): the tether's onset, which a gentle start leaves uncertain by a
few ms (:func:`intruder.diagnosis.recording.onset_sd`), and with it the tether's lag. The
model's ensemble carries its own onset error, not the recording's.

``sd`` = sqrt(sd_packing^2 + sd_fingerprint^2 + sd_measurement^2) is what the report prints
after the value.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import optimize
from scipy.stats import t as stats_t

from . import effects as fx
from .stats import colmean

GRID_1D = 401
GRID_2D = 61
CHAIN_POINTS = 10  # fit coordinates at which a chain effect's shift is tabulated
SPREAD_DRAWS = 400  # tables drawn by fingerprint_spread
SPREAD_SEED = 20261220
LEVEL = 0.90  # the level of the reported interval of a fitted value


def _segment(us: np.ndarray, u: float) -> tuple[int, int, float]:
    """The points (i, j) of the sorted coordinates `us` that u is interpolated between (the
    outermost two beyond either end) and its weight w on j."""
    if u <= us[0]:
        i, j = 0, 1
    elif u >= us[-1]:
        i, j = len(us) - 2, len(us) - 1
    else:
        j = int(np.searchsorted(us, u))
        i = j - 1
    return i, j, (u - us[i]) / (us[j] - us[i]) if us[j] != us[i] else 0.0


def _lagrange(us: np.ndarray, idx: tuple[int, int, int], u: float) -> dict[int, float]:
    """The weights at u of the quadratic through the points `idx` of `us`."""
    w = {}
    for a in idx:
        c = 1.0
        for b in idx:
            if b != a:
                c *= (u - us[b]) / (us[a] - us[b])
        w[a] = c
    return w


def _weights(us: np.ndarray, u: float) -> dict[int, float]:
    """The interpolation weights of :func:`interp_shift` at u on the sorted coordinates `us`
    (the absent point u = 0 among them): between two points, the mean of the quadratics
    through that segment and its neighbour on either side (the one quadratic where the
    segment is at an end; the straight line with two points); past the outermost points, the
    straight line through the last two (a fingerprint's shift is not extrapolated with a
    curvature measured elsewhere, and the priors' edges are simulated, so a fit within its
    prior stays between points)."""
    i, j, w = _segment(us, u)
    if len(us) < 3 or u <= us[0] or u >= us[-1]:
        return {i: 1.0 - w, j: w}
    stencils = [(i - 1, i, j)] if i >= 1 else []
    if j + 1 < len(us):
        stencils.append((i, j, j + 1))
    out: dict[int, float] = {}
    for st in stencils:
        for k, c in _lagrange(us, st, u).items():
            out[k] = out.get(k, 0.0) + c / len(stencils)
    return out


def _points(table: list[tuple[float, np.ndarray]]) -> tuple[np.ndarray, list[int]]:
    """The table's coordinates with u = 0 (shift 0) added, sorted, and the index into the
    table of each (-1 for the added zero)."""
    order = sorted([(0.0, -1)] + [(u, k) for k, u in enumerate(u for u, _ in table)])
    us = np.array([u for u, _ in order])
    same = np.flatnonzero(np.diff(us) <= 0)
    if len(same):  # a quadratic through two points at one coordinate divides by zero
        raise ValueError(
            f"a fingerprint table has two points at coordinate {us[same[0]]:g} (the baseline's "
            "is 0): each magnitude must be tabled once, and none at the effect's absence"
        )
    return us, [k for _, k in order]


def interp_shift(table: list[tuple[float, np.ndarray]], u: float) -> np.ndarray:
    """The shift vector at coordinate u, interpolated between the table's points (with u = 0,
    shift 0 added) by :func:`_weights`, extrapolated linearly past the outermost ones; NaN
    entries -> 0.

    Piecewise-quadratic, not linear, because a coordinate cannot make every feature's shift
    linear at once: the ramp's coordinate sqrt(t_r) suits the tension (the time to reach a load
    goes as sqrt(2 t_r x / V)), while the tether's lag, the sharpest feature where the positions
    are recorded, is t_r / 2, quadratic in it. Between the ramp's points 0.15 and 0.4 s a chord
    in sqrt(t_r) reads a lag of 0.1 s (t_r = 0.2 s) at t_r = 0.190 s, 4.8 % short, and
    0.04 s (0.08 s) at 0.074 s, 7 % short, more than the 2-3 % width of a ramp's interval with
    the positions. The quadratics reproduce a shift linear or quadratic in the coordinate
    exactly."""
    us, order = _points(table)
    F = len(table[0][1])
    Y = [np.zeros(F) if k < 0 else np.nan_to_num(table[k][1]) for k in order]
    return sum(c * Y[p] for p, c in _weights(us, u).items())


def interp_matrix(us_table: list[float], grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The linear map of :func:`interp_shift`: A (len(grid) x (P + 1)) with shift(grid) = A Y,
    Y the table's shifts in coordinate order with u = 0 (shift 0) added; and that order (the
    index into the table of each row of Y, -1 for the added zero)."""
    us, order = _points([(u, None) for u in us_table])
    A = np.zeros((len(grid), len(us)))
    for g, u in enumerate(grid):
        for p, c in _weights(us, float(u)).items():
            A[g, p] += c
    return A, np.array(order)


def fingerprint_spread(
    e: fx.Effect,
    r: np.ndarray,
    mean: np.ndarray,
    sd: np.ndarray,
    table: list[tuple[float, np.ndarray]],
    rows: list[np.ndarray],
    draws: int = SPREAD_DRAWS,
    seed: int = SPREAD_SEED,
) -> dict:
    """How far the table's sampling noise moves the fit (module docstring). `rows[k]`: the
    paired differences behind `table[k]`'s shift, one row per packing, the packings in the
    same order for every point. A drawn table is the table plus
    sum_j z_j (D_j - mean D) / sqrt(n (n - 1)), z_j ~ N(0, 1) per packing j and shared by
    every point: the sampling noise of a mean of n rows, with the covariance of the rows, so
    the features of one packing (its intruder surfacing early moves a dozen of them at once)
    and the points measured on one packing move together; each draw is scaled by
    sqrt((n - 1) / chi2_{n-1}), because that covariance is itself estimated from n rows (the
    draws are then Student-t with n - 1 degrees of freedom, the predictive law of a mean whose
    variance is estimated). Each table is refitted on the grid
    of :func:`fit_single`; returns the refitted values' median and half their 16-84 % range,
    in the parameter's units."""
    lo, hi = prior_coordinates(e)
    n = min((len(R) for R in rows), default=0)
    if lo == hi or not table or n < 2:
        return {
            "sd": math.nan if n < 2 else 0.0,
            "median": math.nan,
            "draws": 0,
            "coordinates": np.zeros(0),
        }
    grid = np.linspace(lo, hi, GRID_1D)
    A, order = interp_matrix([u for u, _ in table], grid)
    ok = np.isfinite(r) & np.isfinite(mean) & np.isfinite(sd)
    R = (r[ok] - mean[ok]) / sd[ok]
    F = int(ok.sum())
    Y = np.zeros((len(order), F))
    W = np.zeros((len(order), n, F))  # per point: the rows' deviations, scaled to the mean's noise
    for p, k in enumerate(order):
        if k >= 0:
            Y[p] = np.nan_to_num(np.asarray(table[k][1], float)[ok]) / sd[ok]
            D = np.asarray(rows[k], float)[:n][:, ok] / sd[ok]
            W[p] = np.nan_to_num(D - colmean(D)) / math.sqrt(n * (n - 1))
    rng = np.random.default_rng(seed)
    us = []
    for chunk in np.array_split(np.arange(draws), max(1, draws // 100)):
        # the covariance is itself estimated from n rows: each draw's scale from its posterior
        # (sqrt((n - 1) / chi2_{n-1})), so that a draw is Student-t with n - 1 degrees of freedom
        scale = np.sqrt((n - 1) / rng.chisquare(n - 1, size=len(chunk)))
        z = rng.standard_normal((len(chunk), n)) * scale[:, None]
        Yd = Y[None] + np.einsum("dj,pjf->dpf", z, W)
        shifts = np.einsum("gp,dpf->dgf", A, Yd)
        chi = ((R[None, None, :] - shifts) ** 2).sum(axis=2)
        us += [float(grid[i]) for i in np.argmin(chi, axis=1)]
    return _spread(e, np.array(us), draws=draws)


def _spread(e: fx.Effect, us: np.ndarray, draws: int) -> dict:
    """The sd of refitted values (half their 16-84 % range, in the parameter's units), their
    median, and the refitted fit coordinates themselves (for :func:`interval`)."""
    us = np.asarray(us, float)
    v = np.array([fx.from_coordinate(e, u) for u in us], float)
    ok = np.isfinite(v)
    if not ok.any():
        return {"sd": math.nan, "median": math.nan, "draws": draws, "coordinates": us[ok]}
    p16, p50, p84 = np.percentile(v[ok], [16, 50, 84])
    return {
        "sd": float(0.5 * (p84 - p16)),
        "median": float(p50),
        "draws": draws,
        "coordinates": us[ok],
    }


def grid_shifts(
    e: fx.Effect, table: list[tuple[float, np.ndarray]], sd: np.ndarray, ok: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The grid of :func:`fit_single` over `e`'s prior and the table's shift at each of its
    points, on the features `ok`, in units of `sd` (grid points x features)."""
    lo, hi = prior_coordinates(e)
    grid = np.linspace(lo, hi, GRID_1D)
    A, order = interp_matrix([u for u, _ in table], grid)
    Y = (
        np.array(
            [
                np.zeros(int(ok.sum()))
                if k < 0
                else np.nan_to_num(np.asarray(table[k][1], float)[ok])
                for k in order
            ]
        )
        / sd[ok]
    )
    return grid, A @ Y


def measurement_spread(
    e: fx.Effect,
    r: np.ndarray,
    r_err: np.ndarray,
    mean: np.ndarray,
    sd: np.ndarray,
    table: list[tuple[float, np.ndarray]],
    draws: int = SPREAD_DRAWS,
    seed: int = SPREAD_SEED + 1,
) -> dict:
    """How far the recording's own measurement error moves the fit: the features with a
    measurement sd `r_err` > 0 (the tether's lag, whose onset a gentle start makes uncertain:
    :func:`intruder.diagnosis.recording.onset_sd`) drawn about their recorded values, each
    draw refitted on the grid of :func:`fit_single`. Returns the refitted values' median and
    half their 16-84 % range, in the parameter's units; sd 0 when no feature has an error."""
    lo, hi = prior_coordinates(e)
    err = np.nan_to_num(np.asarray(r_err, float))
    ok = np.isfinite(r) & np.isfinite(mean) & np.isfinite(sd)
    if lo == hi or not table or not (err[ok] > 0).any():
        return {"sd": 0.0, "median": math.nan, "draws": 0, "coordinates": np.zeros(0)}
    grid, shifts = grid_shifts(e, table, sd, ok)
    rng = np.random.default_rng(seed)
    Rd = (r[ok] - mean[ok] + rng.standard_normal((draws, int(ok.sum()))) * err[ok]) / sd[ok]
    chi = ((Rd[:, None, :] - shifts[None]) ** 2).sum(axis=2)
    return _spread(e, grid[np.argmin(chi, axis=1)], draws=draws)


def packing_spread(
    e: fx.Effect,
    r: np.ndarray,
    X: np.ndarray,
    sd: np.ndarray,
    table: list[tuple[float, np.ndarray]],
    u_fit: float,
    X_effect: np.ndarray | None = None,
) -> dict:
    """How far the fit would move were the recording another packing (module docstring):
    each fit packing j in turn is a pseudo-recording, fitted on the grid of :func:`fit_single`
    against the mean of the other packings (leave-one-out), on the features the recording's
    fit uses. The pseudo-recording is `X_effect[j]`, packing j with the effect applied at its
    fitted value (chain effects: exactly, so that a gain also scales the packing's own
    deviation), or else X[j] plus the fitted shift. Returns the sd (ddof 1) of those fits, in
    the parameter's units, and their median."""
    lo, hi = prior_coordinates(e)
    X = np.asarray(X, float)
    n = len(X)
    if lo == hi or n < 3:
        return {"sd": math.nan, "median": math.nan, "n": n, "coordinates": np.zeros(0)}
    ok = np.isfinite(r) & np.isfinite(sd)  # the features the recording's fit uses
    grid, shifts = grid_shifts(e, table, sd, ok)
    s_fit = np.nan_to_num(interp_shift(table, u_fit)[ok]) / sd[ok]
    us = []
    for j in range(n):
        rest = colmean(np.delete(X[:, ok], j, axis=0))
        R = (
            (np.asarray(X_effect, float)[j, ok] - rest) / sd[ok]
            if X_effect is not None
            else (X[j, ok] - rest) / sd[ok] + s_fit
        )
        use = np.isfinite(R)  # a feature this packing or the others lack stays out
        chi = ((np.nan_to_num(R)[None, :] - shifts) ** 2 * use[None, :]).sum(axis=1)
        us.append(float(grid[int(np.argmin(chi))]))
    us = np.array(us)
    v = np.array([fx.from_coordinate(e, u) for u in us], float)
    ok = np.isfinite(v)
    if ok.sum() < 3:
        return {"sd": math.nan, "median": math.nan, "n": n, "coordinates": us}
    return {
        "sd": float(np.std(v[ok], ddof=1)),
        "median": float(np.median(v[ok])),
        "n": n,
        "coordinates": us[ok],
    }


def chi2(r: np.ndarray, mu: np.ndarray, sd: np.ndarray) -> float:
    ok = np.isfinite(r) & np.isfinite(mu) & np.isfinite(sd)
    return float(np.sum(((r[ok] - mu[ok]) / sd[ok]) ** 2))


def prior_coordinates(e: fx.Effect) -> tuple[float, float]:
    lo, hi = (fx.fit_coordinate(e, v) for v in e.prior)
    return min(lo, hi), max(lo, hi)


def chain_coordinates(e: fx.Effect) -> list[float]:
    """The CHAIN_POINTS fit coordinates across a chain effect's prior at which its shift is
    tabulated (from the baseline traces passed through the effect): geometric where the
    prior's coordinate is bounded away from 0 (the low-pass, 1/f_c), else evenly spaced
    without the absent end."""
    lo, hi = prior_coordinates(e)
    us = np.geomspace(lo, hi, CHAIN_POINTS) if lo > 0 else np.linspace(lo, hi, CHAIN_POINTS + 1)[1:]
    return [float(u) for u in us]


def fit_single(
    e: fx.Effect,
    r: np.ndarray,
    mean: np.ndarray,
    sd: np.ndarray,
    table: list[tuple[float, np.ndarray]],
    exact=None,
    table_rows: list[np.ndarray] | None = None,
    X_fit: np.ndarray | None = None,
    effect_rows=None,
    r_err: np.ndarray | None = None,
) -> dict:
    """The best coordinate of one effect. `exact(value) -> mean vector`, when given (chain
    effects), refines the tabulated minimum with the effect applied exactly. `table_rows`, the
    paired differences behind each point of the table, give the fit's ``sd_fingerprint``
    (:func:`fingerprint_spread`); `X_fit`, the fit packings' features, gives ``sd_packing``
    (:func:`packing_spread`), with `effect_rows(value)` -> those packings' features with the
    effect applied exactly (chain effects) when given; without them only the chi2 interval is
    known. `r_err`, the recording's own measurement sd per feature (or None), gives
    ``sd_measurement`` (:func:`measurement_spread`); `sd` is expected to hold it already (the
    ensemble's sd and the recording's error in quadrature), so that the chi2 weighs the
    feature by both."""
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
        res = optimize.minimize_scalar(
            lambda u: chi2(r, exact(fx.from_coordinate(e, u)), sd),
            bounds=(max(a, lo), min(b, hi)),
            method="bounded",
            options={"xatol": 1e-4 * (hi - lo)},
        )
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
    entry = {
        "effect": e.name,
        "kind": e.kind,
        "value": value,
        "coordinate": u_best,
        "evidence": {
            "chi2_absent": chi0,
            "chi2_fitted": chi_best,
            "delta_chi2": chi0 - chi_best,
            "n_parameters": 0 if lo == hi else 1,
        },
        "explained": float(1 - chi_best / chi0) if chi0 > 0 else 0.0,
        "parameters": {},
    }
    if e.parameter:
        v_lo, v_hi = sorted([fx.from_coordinate(e, u_lo), fx.from_coordinate(e, u_hi)])
        sd_chi2 = 0.5 * (v_hi - v_lo)
        # at an end of the range fitted (within a thousandth of it: the exact refinement of a
        # chain effect stops a hair inside), the value is a bound
        tol = 1e-3 * (hi - lo)
        edge = bool(len(grid) > 1 and (u_best <= lo + tol or u_best >= hi - tol))
        par = {
            "value": value,
            "low": v_lo,
            "high": v_hi,
            "sd_chi2": sd_chi2,
            "unit": e.unit,
            "at_prior_edge": edge,
            "prior": list(e.prior),
        }
        recording_sd = sd_chi2
        parts = {}
        if X_fit is not None:
            rows = effect_rows(value) if effect_rows is not None else None
            parts["packing"] = packing_spread(e, r, X_fit, sd, table, u_best, rows)
            par["sd_packing"] = parts["packing"]["sd"]
            if math.isfinite(par["sd_packing"]):
                recording_sd = par["sd_packing"]
        par["sd"] = recording_sd
        if table_rows is not None:
            parts["fingerprint"] = fingerprint_spread(e, r, mean, sd, table, table_rows)
            par["sd_fingerprint"] = parts["fingerprint"]["sd"]
            if math.isfinite(par["sd_fingerprint"]) and math.isfinite(recording_sd):
                par["sd"] = math.hypot(recording_sd, par["sd_fingerprint"])
        if r_err is not None:
            parts["measurement"] = measurement_spread(e, r, r_err, mean, sd, table)
            par["sd_measurement"] = parts["measurement"]["sd"]
            if math.isfinite(par["sd_measurement"]) and math.isfinite(par["sd"]):
                par["sd"] = math.hypot(par["sd"], par["sd_measurement"])
        par.update(interval(e, u_best, parts, (u_lo, u_hi)))
        if edge:  # a value at the prior's edge is a bound on the parameter, not a fit
            end = hi if abs(u_best - hi) < abs(u_best - lo) else lo
            other = lo if end == hi else hi
            # at the end of the largest values the truth may lie above: a lower bound
            par["bound"] = (
                "lower" if fx.from_coordinate(e, end) > fx.from_coordinate(e, other) else "upper"
            )
        entry["parameters"] = {e.parameter: par}
    return entry


def interval(
    e: fx.Effect, u_best: float, parts: dict, chi2_range: tuple[float, float], level: float = LEVEL
) -> dict:
    """The fitted value's `level` interval (``interval``: [low, high] in the parameter's units),
    made in the fit coordinate from the three sources of :func:`fit_single`'s sd: the recording's
    packing scatter (the refitted coordinates of :func:`packing_spread`, n fits: their sd times
    Student's t quantile with n - 1 degrees of freedom), the fingerprint's sampling noise (the
    central `level` range of :func:`fingerprint_spread`'s refits, themselves Student-t) and the
    recording's measurement error (:func:`measurement_spread`'s central range), combined in
    quadrature as half-widths about the fitted coordinate; without the packing part, the chi2
    interval stands for it. Clipped to the effect's wide range (:attr:`Effect.wide`; its prior
    when it has none): the uncertainty of a value near the prior's edge reaches past it. The
    coordinate's map to the value may be non-linear (1/f_c), so the interval need not be
    symmetric about the value."""
    q = 0.5 + level / 2
    half2 = 0.0
    pk = parts.get("packing", {}).get("coordinates", np.zeros(0))
    if len(pk) >= 3:
        half2 += (stats_t.ppf(q, len(pk) - 1) * float(np.std(pk, ddof=1))) ** 2
    else:
        half2 += (0.5 * (chi2_range[1] - chi2_range[0]) * stats_t.ppf(q, 1e6)) ** 2
    for name in ("fingerprint", "measurement"):
        c = parts.get(name, {}).get("coordinates", np.zeros(0))
        if len(c) >= 3:
            lo_c, hi_c = np.percentile(c, [100 * (1 - q), 100 * q])
            half2 += (0.5 * (hi_c - lo_c)) ** 2
    lo, hi = prior_coordinates(e.widened())  # the credible range, not the prior the fit searched
    half = math.sqrt(half2)
    ends = sorted(
        fx.from_coordinate(e, float(np.clip(u, lo, hi))) for u in (u_best - half, u_best + half)
    )
    return {"interval": ends, "interval_level": level}


def _pair_grid(r, mean, sd, t1, t2, g1, g2):
    s1 = np.array([interp_shift(t1, u) for u in g1])
    s2 = np.array([interp_shift(t2, u) for u in g2])
    ok = np.isfinite(r) & np.isfinite(mean) & np.isfinite(sd)
    sd = np.where(ok, sd, 1.0)
    resid = np.where(ok, r - mean, 0.0) / sd
    a, b = np.where(ok, s1 / sd, 0.0), np.where(ok, s2 / sd, 0.0)
    # chi2[i, j] = sum_f (resid - s1[i]/sd - s2[j]/sd)^2 over the finite features
    return ((resid[None, None, :] - a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)


def fit_pair(
    e1: fx.Effect,
    e2: fx.Effect,
    r: np.ndarray,
    mean: np.ndarray,
    sd: np.ndarray,
    t1: list,
    t2: list,
) -> dict:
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
    return {
        "effects": [e1.name, e2.name],
        "values": [v1, v2],
        "evidence": {"chi2_absent": chi0, "chi2_fitted": c},
        "explained": float(1 - c / chi0) if chi0 > 0 else 0.0,
    }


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
    res = optimize.minimize(
        objective,
        x0,
        method="Nelder-Mead",
        bounds=[b1, b2],
        options={
            "xatol": 1e-3 * max(b1[1] - b1[0], b2[1] - b2[0], 1e-9),
            "fatol": 1e-3 * max(c0, 1.0),
            "maxfev": 80,
        },
    )
    if res.fun < c0:
        chi0 = pair["evidence"]["chi2_absent"]
        pair = {
            **pair,
            "values": [
                fx.from_coordinate(e1, float(res.x[0])),
                fx.from_coordinate(e2, float(res.x[1])),
            ],
            "evidence": {**pair["evidence"], "chi2_fitted": float(res.fun)},
            "explained": float(1 - res.fun / chi0) if chi0 > 0 else 0.0,
        }
    return pair


def fit_pairs(candidates: list[fx.Effect], r, mean, sd, tables: dict) -> list[dict]:
    """Every pair of `candidates` (the top single effects), best first."""
    out = [
        fit_pair(a, b, r, mean, sd, tables[a.name], tables[b.name])
        for a, b in itertools.combinations(candidates, 2)
    ]
    return sorted(out, key=lambda p: p["explained"], reverse=True)


def k_chain(e: fx.Effect, value: float, base_k: float) -> dict:
    """For chain_compliance: the chain's own stiffness K_chain = K / value."""
    if e.name == "chain_compliance" and value > 0 and math.isfinite(value):
        return {"K_chain_N_per_m": {"value": base_k / value, "unit": "N/m"}}
    return {}
