"""Stage 4 of the diagnosis: is the recording outside the model's packing-to-packing scatter?

The features of an ensemble of drags (one per packing) are not Gaussian: in some packings the
intruder surfaces before the end of the box and in others it stays, so late-window statistics
split into two groups, and a per-feature t-test on ten members flags a recording of the
minority group. This module therefore never assumes a distribution for the features. It
calibrates the recording's statistics against the ensemble itself, by leave-one-out (LOO):

1. Standardise every feature by the ensemble's mean and sd (sd floored at the feature's
   resolution): z = (x - mean) / (sd sqrt(1 + 1/n)).
2. Two statistics of a standardised vector: ``feature`` = max over features of |z| (one
   feature far off), and ``direction`` = max over the effects' predicted shifts d (unit
   vectors) of z . d / s_d, s_d the members' spread along d (a matched filter: many small
   shifts in the way one effect would move them; signed, since an effect's sign is known).
3. The same statistics for each member against the other n - 1 members (LOO). Members are
   exchangeable with a recording the model explains, so their LOO statistics are a sample of
   the statistic's null distribution: a minority-group member gives a large LOO value and
   widens it, and a recording of that group is no longer "off".
4. p-values from that sample: ``p_conformal`` = (1 + #{LOO >= s}) / (n + 1) (exact, but no
   smaller than 1/(n + 1)) and ``p_tail``, a Student-t tail on log s fitted to the LOO
   sample (of log s for ``feature``, of s for ``direction``; it resolves small p with few
   members). The two statistics share alpha (Bonferroni).

Verdict: ``mismatch`` when the smaller of the two p_tail, doubled, is below alpha *and* the
recording lies beyond every member's LOO value of that statistic (p_conformal = 1/(n + 1));
``borderline`` when it is below 4 alpha without being a mismatch (the caller adds packings
until the call is clear or its budget is spent); ``null`` otherwise.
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
BORDERLINE = 4.0  # p below BORDERLINE * alpha, not a mismatch: add packings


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


def _statistics(z: np.ndarray, Zref: np.ndarray, dirs: dict) -> dict:
    """feature = max |z|; sumsq = z.z; direction = max over d of z.d / sd(Zref.d) (signed)."""
    out = {"feature": float(np.max(np.abs(z))) if len(z) else 0.0, "sumsq": float(z @ z),
           "direction": -math.inf, "which": None}
    for k, d in dirs.items():
        spread = float(np.std(Zref @ d, ddof=1))
        v = float(z @ d) / spread if spread > 0 else 0.0
        if v > out["direction"]:
            out["direction"], out["which"] = v, k
    return out


def loo_statistics(X: np.ndarray, floor: np.ndarray, dirs_shift: dict) -> list[dict]:
    """The statistics of each member against the other members (LOO)."""
    n = len(X)
    out = []
    for i in range(n):
        rest = np.delete(X, i, axis=0)
        mean, sd = scale(rest, floor)
        Z = np.array([zscore(x, mean, sd, n - 1) for x in rest])
        out.append(_statistics(zscore(X[i], mean, sd, n - 1), Z, unit_directions(dirs_shift, sd)))
    return out


def calibrated_p(s: float, null: np.ndarray, log: bool = True) -> dict:
    """p-values of a statistic s against its LOO sample (module docstring, step 4); the tail
    is fitted to log s (a positive statistic: max |z|) or to s itself (the signed matched
    filter)."""
    null = np.asarray(null, float)
    n = len(null)
    p_conf = (1 + int(np.sum(null >= s))) / (n + 1)
    g = (lambda v: np.log(np.fmax(v, 1e-9))) if log else (lambda v: np.asarray(v, float))
    ref = g(null)
    sd = float(np.std(ref, ddof=1)) if n > 2 else 0.0
    if sd <= 0:
        p_tail = 1.0 if s <= float(np.max(null)) else 0.0
    else:
        t = (float(g(s)) - float(np.mean(ref))) / (sd * math.sqrt(1 + 1 / n))
        p_tail = float(stats.t.sf(t, n - 1))
    return {"p_tail": p_tail, "p_conformal": p_conf, "beyond_all": bool(s > float(np.max(null)))}


def mismatch_test(x: np.ndarray, X: np.ndarray, floor: np.ndarray, dirs_shift: dict,
                  alpha: float = ALPHA) -> dict:
    """The recording's feature vector `x` against the members' rows `X` (module docstring)."""
    n = len(X)
    mean, sd = scale(X, floor)
    Z = np.array([zscore(r, mean, sd, n) for r in X])
    z = zscore(x, mean, sd, n)
    dirs = unit_directions(dirs_shift, sd)
    rec = _statistics(z, Z, dirs)
    loo = loo_statistics(X, floor, dirs_shift)
    tests = {}
    for name in ("feature", "direction"):
        null = np.array([s[name] for s in loo])
        if name == "direction" and not dirs:
            continue
        tests[name] = {"statistic": rec[name], "loo_max": float(null.max()),
                       "loo_median": float(np.median(null)),
                       **calibrated_p(rec[name], null, log=(name == "feature"))}
    if "direction" in tests:
        tests["direction"]["along"] = rec["which"]
    k = len(tests)
    best = min(tests, key=lambda q: tests[q]["p_tail"])
    p = min(1.0, k * tests[best]["p_tail"])
    if p < alpha and tests[best]["beyond_all"]:
        verdict = "mismatch"
    elif p < BORDERLINE * alpha:
        verdict = "borderline"
    else:
        verdict = "null"
    return {"verdict": verdict, "p": p, "deciding": best, "tests": tests, "n": n,
            "z": z, "mean": mean, "sd": sd}


def located(names: list[str], z: np.ndarray, X: np.ndarray, floor: np.ndarray) -> list[dict]:
    """Per feature: |z| and whether it lies beyond every member's LOO |z| of that feature and
    beyond the Bonferroni Student-t bar (where the mismatch is, for the report)."""
    n = len(X)
    loo_abs = []
    for i in range(n):
        rest = np.delete(X, i, axis=0)
        mean, sd = scale(rest, floor)
        loo_abs.append(np.abs(zscore(X[i], mean, sd, n - 1)))
    loo_max = np.max(np.array(loo_abs), axis=0)
    crit = float(stats.t.ppf(1 - ALPHA / (2 * max(len(names), 1)), max(n - 1, 2)))
    return [{"feature": nm, "z": float(z[j]), "loo_max": float(loo_max[j]),
             "off": bool(abs(z[j]) > max(loo_max[j], crit))} for j, nm in enumerate(names)]


def paired_improvement(d_before: np.ndarray, d_after: np.ndarray, alpha: float = ALPHA) -> dict:
    """Is d_after smaller than d_before, packing by packing? One-sided paired t on
    log(d_before / d_after) over the held-out packings."""
    y = np.log(np.fmax(d_before, 1e-9) / np.fmax(d_after, 1e-9))
    h = len(y)
    mean = float(np.mean(y))
    sd = float(np.std(y, ddof=1)) if h > 1 else 0.0
    t = mean / (sd / math.sqrt(h)) if sd > 0 else (math.inf if mean > 0 else 0.0)
    crit = float(stats.t.ppf(1 - alpha, max(h - 1, 1)))
    return {"mean_log_ratio": mean, "t": t, "critical": crit, "significant": bool(t > crit),
            "ratio": float(math.exp(mean))}


def residual_within_null(r: np.ndarray, after: np.ndarray, sd: np.ndarray, loo: list[dict],
                         alpha: float = ALPHA) -> dict:
    """Does the recording lie within the null spread of the model with the fitted effect?
    `after`: the features of the model with the effect on the held-out packings (rows); the
    recording is standardised by their mean and by the larger of the baseline's sd and their
    own (an effect may widen the scatter, e.g. a low-pass spreads the drops' timing), and its
    max |z| and z.z are compared with the baseline members' LOO values of the same
    statistics (alpha shared)."""
    h = len(after)
    mean, sd_after = scale(after, np.zeros(after.shape[1]))
    # a feature the baseline lacks (sd NaN) stays out, as in the mismatch test
    z = zscore(r, mean, np.where(np.isfinite(sd), np.fmax(sd, np.nan_to_num(sd_after)), np.nan), h)
    out = {"within": True, "tests": {}}
    for name, s in (("feature", float(np.max(np.abs(z)))), ("sumsq", float(z @ z))):
        p = calibrated_p(s, np.array([m[name] for m in loo]))
        out["tests"][name] = {"statistic": s, **p}
        if 2 * p["p_tail"] < alpha and p["beyond_all"]:
            out["within"] = False
    return out
