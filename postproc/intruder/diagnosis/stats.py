"""The mismatch test's statistics: is the recording outside the model's packing-to-packing scatter?

The features of an ensemble of drags (one per packing) are not Gaussian: in some packings the
intruder surfaces early and in others late, one packing may load its first peak twice as
slowly as the rest, and a per-feature t-test on ten members flags a recording that resembles
such a member. This module calibrates every test on the ensemble itself, by leave-one-out
(LOO), feature by feature:

1. Standardise every feature by the ensemble's mean and sd (sd floored at the feature's
   resolution and at 2 % of its value): z = (x - mean) / (sd sqrt(1 + 1/n)); a feature the
   recording measures with an error e of its own that the members do not carry (the
   tether's lag after a gentle start) takes sqrt(sd^2 (1 + 1/n) + e^2) instead.
2. Each member against the other n - 1 (LOO) gives z_i. Members are exchangeable with a
   recording the model explains, so the z_i are a sample of that feature's null. Were the
   feature Gaussian they would follow Student's t with n - 2 degrees of freedom; a bimodal or
   heavy-tailed feature spreads them wider, by the factor
   s_f = max(1, sd(z_i) / sd(t_{n-2})), and the recording's z is judged as z / s_f against
   t_{n-1} (two-sided). The same for the matched filter: for each effect's predicted shift d
   (its fingerprint, standardised, unit length) the recording's projection z.d over the sd of
   the members' LOO projections z_i.d, one-sided (an effect's sign is known).
   A third statistic, z.z, catches many features off a little along no effect's direction
   (physics outside the library): its LOO sample's log is fitted with a Student-t tail.
3. A feature, direction or z.z counts only if the recording also lies beyond every member's
   LOO value of it: a recording like one of the members is never off, however few they are.

Verdict, with p the Bonferroni p of the counted features (times F), of the counted
directions (times D) or of z.z, times 3 for the three families: ``mismatch`` when p is below
alpha / 4; ``borderline`` when p lies between alpha / 4 and alpha (``lean`` mismatch), or p is
at least alpha but the p over all features and directions is below 4 alpha (``lean`` null):
the caller adds packings until the call is clear or its budget is spent, and then decides by
the lean; ``null`` otherwise. The band is symmetric about alpha on a log scale: a p of 0.047
is no clearer a call than one of 0.053.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats

ALPHA = 0.05
# no feature is compared more finely than this share of its value: a load cell's calibration
# is good to about 1-2 %, and a model is not expected to reproduce a statistic more closely
RELATIVE_FLOOR = 0.02
BORDERLINE = 4.0  # p within a factor BORDERLINE of alpha (either side): add packings


def colmean(X: np.ndarray, axis: int = 0) -> np.ndarray:
    """Mean over the finite entries of each column; NaN (silently) where there are none."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(X, axis=axis)


def scale(X: np.ndarray, floor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and sd of each column over finite rows; sd floored by `floor` (the feature's
    resolution), RELATIVE_FLOOR |mean| and 1e-12."""
    with warnings.catch_warnings(), np.errstate(invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns give NaN, handled below
        mean = np.nanmean(X, axis=0)
        sd = np.nanstd(X, axis=0, ddof=1)
    rel = np.abs(np.nan_to_num(mean)) * RELATIVE_FLOOR
    sd = np.fmax(np.nan_to_num(sd), np.fmax(floor, np.fmax(rel, 1e-12)))
    sd[~np.isfinite(mean)] = np.nan
    return mean, sd  # mean NaN where no member has the feature: it then contributes nothing


def with_error(sd: np.ndarray, err: np.ndarray | None, n: int | None = None) -> np.ndarray:
    """The sd to compare the recording by: the ensemble's `sd` and the recording's own
    measurement sd `err` per feature (None or 0: none) in quadrature. With `n`, for
    :func:`zscore`, which widens its sd by sqrt(1 + 1/n) for the ensemble mean's own error:
    the recording's error is then added unwidened."""
    e2 = np.zeros(1) if err is None else np.nan_to_num(np.asarray(err, float)) ** 2
    if not (e2 > 0).any():
        return sd  # exactly: a recording without such an error is compared as before
    return np.where(e2 > 0, np.sqrt(sd**2 + (e2 / (1 + 1 / n) if n else e2)), sd)


def zscore(x: np.ndarray, mean: np.ndarray, sd: np.ndarray, n: int) -> np.ndarray:
    """Standardised vector; a feature the recording or the ensemble lacks contributes 0."""
    return np.nan_to_num((np.asarray(x, float) - mean) / (sd * math.sqrt(1 + 1 / n)))


def unit_directions(shifts: dict, sd: np.ndarray) -> dict:
    """{label: predicted shift / sd, normalised}; shifts of zero length dropped."""
    out = {}
    for k, s in shifts.items():
        d = np.nan_to_num(np.asarray(s, float) / sd)
        norm = np.linalg.norm(d)
        if norm > 0:
            out[k] = d / norm
    return out


def loo_z(X: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Each member (row) standardised against the other members: the LOO sample, n x F."""
    n = len(X)
    out = np.empty_like(np.asarray(X, float))
    for i in range(n):
        rest = np.delete(X, i, axis=0)
        mean, sd = scale(rest, floor)
        out[i] = zscore(X[i], mean, sd, n - 1)
    return out


def _t_sd(dof: int) -> float:
    return math.sqrt(dof / (dof - 2)) if dof > 2 else 1.0


def inflation(Zloo: np.ndarray) -> np.ndarray:
    """Per feature: how much wider the LOO sample is than Student's t_{n-2} (at least 1)."""
    n = len(Zloo)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sd = np.nanstd(Zloo, axis=0, ddof=1)
    return np.fmax(1.0, np.nan_to_num(sd, nan=1.0) / _t_sd(n - 2))


def feature_tests(z: np.ndarray, Zloo: np.ndarray, n: int) -> list[dict]:
    """Per feature j: z, the inflation s_f, p (two-sided, not yet Bonferroni), beyond_all."""
    s = inflation(Zloo)
    zmax = np.nanmax(np.abs(Zloo), axis=0)
    p = np.minimum(1.0, 2 * stats.t.sf(np.abs(z) / s, n - 1))
    return [
        {
            "index": j,
            "z": float(z[j]),
            "inflation": float(s[j]),
            "p": float(p[j]),
            "loo_max": float(zmax[j]),
            "beyond_all": bool(abs(z[j]) > zmax[j]),
        }
        for j in range(len(z))
    ]


def direction_tests(z: np.ndarray, Zloo: np.ndarray, dirs: dict, n: int) -> list[dict]:
    """Per direction: the recording's projection over the members' LOO spread along it (all
    directions at once: the detectability runs this test some 300 times per diagnosis)."""
    if not dirs:
        return []
    keys = list(dirs)
    D = np.array([dirs[k] for k in keys], float).T  # features x directions
    proj = Zloo @ D  # members x directions
    spread = np.std(proj, axis=0, ddof=1)
    keep = spread > 0
    t = (z @ D)[keep] / spread[keep]
    top = proj.max(axis=0)[keep] / spread[keep]
    p = stats.t.sf(t, n - 1)
    return [
        {
            "direction": k,
            "t": float(ti),
            "p": float(pi),
            "loo_max": float(mi),
            "beyond_all": bool(ti > mi),
        }
        for k, ti, pi, mi in zip([k for k, ok in zip(keys, keep) if ok], t, p, top)
    ]


def unbiased_length2(D: np.ndarray) -> float:
    """The squared length of the mean of the rows of `D` (paired differences, one row per
    packing) without the bias of their scatter: sum over features of mean^2 - var/h (h rows,
    var with ddof 1; a feature not finite in every row is left out). Its expectation is the
    true mean's squared length; it can be <= 0 when the rows differ by noise alone."""
    D = np.asarray(D, float)
    D = D[:, np.isfinite(D).all(axis=0)]
    h = len(D)
    m = D.mean(axis=0)
    v = D.var(axis=0, ddof=1) if h > 1 else np.zeros_like(m)
    return float(np.sum(m * m - v / h))


def expected_direction_t(rows: np.ndarray, sd: np.ndarray, Zloo: np.ndarray, n: int) -> float:
    """The t the direction test gives on average for a recording that carries an effect: its
    paired differences `rows` (k x F: the effect's drag minus the baseline's on the same
    packing, the fingerprint table's rows), in the test's z units (sd of the `n` members, as
    :func:`zscore`), projected on their mean's direction (the test's direction), over the
    members' LOO spread along it. The mean's squared length is taken without the bias of the
    rows' own scatter (:func:`unbiased_length2`), so a shift within that scatter counts 0:
    with k = 3 packings its raw length is about sqrt(F/3) scatter units when the effect
    changes nothing. NaN without two rows."""
    Z = np.nan_to_num(np.asarray(rows, float) / (np.asarray(sd, float) * math.sqrt(1 + 1 / n)))
    k = len(Z)
    if k < 2:
        return float("nan")
    m = Z.mean(axis=0)
    norm = float(np.linalg.norm(m))
    if norm == 0:
        return 0.0
    spread = float(np.std(np.nan_to_num(Zloo) @ (m / norm), ddof=1))
    return max(unbiased_length2(Z), 0.0) / norm / spread if spread > 0 else float("nan")


def direction_critical(directions: int, n: int, alpha: float = ALPHA, families: int = 3) -> float:
    """The t a direction must reach for a mismatch: its one-sided p times the `directions`
    tested and the `families` below `alpha`, against Student's t with n - 1 degrees of freedom
    (:func:`mismatch_test`)."""
    return float(stats.t.isf(alpha / (families * max(directions, 1)), max(n - 1, 1)))


def detection_power(expected_t: float, critical: float, n: int) -> float:
    """The chance that the direction test calls a mismatch for a recording whose expected t is
    `expected_t`: the recording's own packing scatters its t about that by the null's Student
    t (n - 1 degrees of freedom), so P(t > critical) = sf(critical - expected_t). NaN when
    `expected_t` is."""
    if not math.isfinite(expected_t):
        return float("nan")
    return float(stats.t.sf(critical - expected_t, max(n - 1, 1)))


def sumsq_test(z: np.ndarray, Zloo: np.ndarray) -> dict:
    """z.z of the recording against the members' LOO z.z (many features off a little, along no
    effect's direction): a Student-t tail fitted to log z.z of the LOO sample."""
    S = np.einsum("ij,ij->i", np.nan_to_num(Zloo), np.nan_to_num(Zloo))
    s = float(np.nan_to_num(z) @ np.nan_to_num(z))
    logs = np.log(np.fmax(S, 1e-12))
    n = len(S)
    sd = float(np.std(logs, ddof=1)) if n > 2 else 0.0
    if sd > 0:
        p = float(
            stats.t.sf(
                (math.log(max(s, 1e-12)) - float(np.mean(logs))) / (sd * math.sqrt(1 + 1 / n)),
                n - 1,
            )
        )
    else:
        p = 0.0 if s > float(np.max(S)) else 1.0
    return {
        "statistic": s,
        "p": p,
        "loo_max": float(np.max(S)),
        "beyond_all": bool(s > float(np.max(S))),
    }


def _family(tests: list[dict]) -> tuple[float, dict | None, float]:
    """(Bonferroni p over the counted tests, the deciding one, Bonferroni p over all)."""
    if not tests:
        return 1.0, None, 1.0
    k = len(tests)
    counted = [x for x in tests if x["beyond_all"]]
    best = min(counted, key=lambda x: x["p"]) if counted else None
    p_counted = min(1.0, k * best["p"]) if best else 1.0
    p_all = min(1.0, k * min(x["p"] for x in tests))
    return p_counted, best, p_all


def mismatch_test(
    x: np.ndarray,
    X: np.ndarray,
    floor: np.ndarray,
    dirs_shift: dict,
    alpha: float = ALPHA,
    names: list[str] | None = None,
    x_error: np.ndarray | None = None,
    Zloo: np.ndarray | None = None,
) -> dict:
    """The recording's feature vector `x` against the members' rows `X` (module docstring);
    `x_error`: the recording's own measurement sd per feature, beyond the members' (or None);
    `Zloo`: the members' LOO sample, :func:`loo_z` of `X`, when already made (it depends on
    the members only)."""
    n = len(X)
    mean, sd = scale(X, floor)
    z = zscore(x, mean, with_error(sd, x_error, n), n)
    Zloo = loo_z(X, floor) if Zloo is None else Zloo
    feats = feature_tests(z, Zloo, n)
    dirs = direction_tests(z, Zloo, unit_directions(dirs_shift, sd), n)
    ss = sumsq_test(z, Zloo)
    pf, bf, pf_all = _family(feats)
    pd_, bd, pd_all = _family(dirs)
    ps, _, ps_all = _family([ss])
    families = 3 if dirs else 2
    p = min(1.0, families * min(pf, pd_, ps))
    p_all = min(1.0, families * min(pf_all, pd_all, ps_all))
    # the band is symmetric about alpha (on a log scale): a p just under alpha is as unsure a
    # call as one just over it, and both get more packings before the call is made
    if p < alpha / BORDERLINE:
        verdict, lean = "mismatch", "mismatch"
    elif p < alpha:
        verdict, lean = "borderline", "mismatch"
    elif p_all < BORDERLINE * alpha:
        verdict, lean = "borderline", "null"
    else:
        verdict, lean = "null", "null"
    tests = {}
    if bf or feats:
        b = bf or min(feats, key=lambda q: q["p"])
        tests["feature"] = {
            **b,
            "feature": names[b["index"]] if names else b["index"],
            "p_bonferroni": min(1.0, len(feats) * b["p"]),
        }
    if dirs:
        b = bd or min(dirs, key=lambda q: q["p"])
        tests["direction"] = {**b, "p_bonferroni": min(1.0, len(dirs) * b["p"])}
    tests["sumsq"] = {**ss, "p_bonferroni": ss["p"]}
    deciding = min((pf, "feature"), (pd_, "direction"), (ps, "sumsq"))[1]
    return {
        "verdict": verdict,
        "lean": lean,
        "p": p,
        "p_all": p_all,
        "deciding": deciding,
        "tests": tests,
        "n": n,
        "z": z,
        "mean": mean,
        "sd": sd,
        "Zloo": Zloo,
    }


def located(names: list[str], z: np.ndarray, Zloo: np.ndarray) -> list[dict]:
    """Per feature: z, the members' LOO maximum |z|, the inflated Bonferroni p, and whether it
    is off (beyond every member and p < alpha): where the mismatch is, for the report."""
    n = len(Zloo)
    out = []
    for t in feature_tests(z, Zloo, n):
        pb = min(1.0, len(names) * t["p"])
        out.append(
            {
                "feature": names[t["index"]],
                "z": t["z"],
                "loo_max": t["loo_max"],
                "p_bonferroni": pb,
                "off": bool(t["beyond_all"] and pb < ALPHA),
            }
        )
    return out


def t_critical(alpha: float, dof: int) -> float:
    """One-sided critical value of Student's t at level `alpha` with `dof` degrees of freedom."""
    return float(stats.t.ppf(1 - alpha, dof))


def paired_improvement(d_before: np.ndarray, d_after: np.ndarray, alpha: float = ALPHA) -> dict:
    """Is d_after smaller than d_before, packing by packing? One-sided paired t on
    log(d_before / d_after) over the held-out packings."""
    y = np.log(np.fmax(d_before, 1e-9) / np.fmax(d_after, 1e-9))
    h = len(y)
    mean = float(np.mean(y))
    sd = float(np.std(y, ddof=1)) if h > 1 else 0.0
    t = mean / (sd / math.sqrt(h)) if sd > 0 else (math.inf if mean > 0 else 0.0)
    crit = t_critical(alpha, max(h - 1, 1))
    return {
        "alpha": alpha,
        "mean_log_ratio": mean,
        "t": t,
        "critical": crit,
        "significant": bool(t > crit),
        "ratio": float(math.exp(mean)),
    }


def residual_within_null(
    r: np.ndarray, after: np.ndarray, sd: np.ndarray, Zloo: np.ndarray, alpha: float = ALPHA
) -> dict:
    """Does the recording lie within the null spread of the model with the fitted effect?
    `after`: the features of the model with the effect on the held-out packings (rows); the
    recording is standardised by their mean and by the larger of the baseline's sd and their
    own (an effect may widen the scatter, e.g. a low-pass spreads the drops' timing), then
    tested feature by feature as in the mismatch test, with the baseline's LOO sample `Zloo`
    (its inflation and its maxima)."""
    h = len(after)
    mean, sd_after = scale(after, np.zeros(after.shape[1]))
    # a feature the baseline lacks (sd NaN) stays out, as in the mismatch test
    z = zscore(r, mean, np.where(np.isfinite(sd), np.fmax(sd, np.nan_to_num(sd_after)), np.nan), h)
    pf, worst, _ = _family(feature_tests(z, Zloo, len(Zloo)))
    ss = sumsq_test(z, Zloo)
    ps, _, _ = _family([ss])
    p = min(1.0, 2 * min(pf, ps))
    return {
        "within": bool(p >= alpha),
        "p_bonferroni": p,
        "worst": None if worst is None else {"index": worst["index"], "z": worst["z"]},
        "sumsq": ss,
    }


def shrunk_correlation(Z: np.ndarray) -> np.ndarray:
    """The correlation of the columns of `Z` (rows: samples), shrunk towards the identity by
    Schafer and Strimmer's (2005) estimate of the optimal intensity; a column not finite in
    every row, or constant, is uncorrelated with every other."""
    Z = np.asarray(Z, float)
    n, F = Z.shape
    C = np.eye(F)
    ok = np.isfinite(Z).all(axis=0)
    if n < 3:
        return C
    X = Z[:, ok]
    sd = X.std(axis=0, ddof=1)
    good = sd > 0
    idx = np.flatnonzero(ok)[good]
    X = (X[:, good] - X[:, good].mean(axis=0)) / sd[good]
    if X.shape[1] < 2:
        return C
    W = X[:, :, None] * X[:, None, :]  # n x k x k
    R = W.sum(axis=0) / (n - 1)
    varR = n / (n - 1) ** 3 * ((W - W.mean(axis=0)) ** 2).sum(axis=0)
    off = ~np.eye(len(idx), dtype=bool)
    lam = float(np.clip(varR[off].sum() / max((R[off] ** 2).sum(), 1e-300), 0.0, 1.0))
    Rs = (1 - lam) * R
    np.fill_diagonal(Rs, 1.0)
    C[np.ix_(idx, idx)] = Rs
    return C
