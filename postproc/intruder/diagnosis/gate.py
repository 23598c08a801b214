"""Stage 6 of the diagnosis: the claim gate.

An effect is *named* only when three things hold, all judged on packings the fit never saw
(the held-out packings), with the effect rerun there at its fitted value:

1. **It fits significantly better than the baseline.** Per held-out packing p,
   d(p) = sum over features of ((r - x(p)) / (sd s_f))^2 for the baseline drag and for the
   drag with the effect; a one-sided paired t-test on log(d_before / d_after) at alpha. The
   unit of a feature (:func:`units`) is the fit packings' sd times its inflation s_f, the
   factor by which the baseline's leave-one-out sample of it is wider than Student's t
   (:func:`intruder.diagnosis.stats.inflation`): the scale on which the mismatch test and
   the residual test judge it. A heavy-tailed feature (the first loading's exponent, whose
   fit on a short first rise is ill-conditioned in some packings) then weighs in the distance
   as it does in those tests, instead of deciding it: with the plain sd, one such feature of
   one held-out packing gave d = 1270 of which 1132 was that feature (the rig's plain ramp on
   the tension channel).
2. **It beats the runner-up, by a margin and significantly**: the two best effects of the
   ranking (made on the fit packings) are both rerun on the held-out packings, the one with
   the smaller held-out distance is the candidate. The margin is where the recording lies on
   the axis between the two (:func:`position`): +1 at the candidate's held-out mean, -1 at the
   runner-up's, 0 midway; it must be at least :data:`MARGIN`, and a one-sided paired t-test of
   log(d_other / d_candidate) against 0 must pass at the look's level, as the improvement's
   does. The position, not the ratio of the two distances, measures the margin because the
   features that neither effect changes, or that both leave equally far from the recording
   (a rig that differs from the model in ways no effect names), add the same amount to both
   distances: they drive the ratio towards 1 whatever the lead, and cancel from the
   position. On the independent rig's rolling resistance with the spin channel the
   candidate's distances were 311-517 and the runner-up's 377-764 (ratio 1.22, t 3.06 on 8
   packings) while the recording lay at 0.94 on the axis between them. The held-out packings both choose the
   candidate and measure its lead, so a lead carried by one or two of four packings (the own
   generator's subtle rolling resistance, to which the gain was nearer than the rolling
   resistance by 1.84, 3.10, 0.83 and 1.98 on its four) is not evidence for the name. A
   runner-up that explains nothing on the fit packings is beaten by default.
3. **What remains lies within the null spread**: the recording against the held-out drags
   with the effect is no longer a mismatch (:func:`intruder.diagnosis.stats.residual_within_null`).

**Sequential looks.** A call that fails only narrowly (:func:`borderline`) is not decided on
four packings: four more packings the fit never saw are added and the gate is judged again on
all eight (:data:`LOOKS`); that is the budget. Because the claim may then be made at either of
two looks, the improvement test of each look runs at the nominal level :data:`LOOK_ALPHA`
(Pocock's design, with the level set for the paired t-test at 4 and 8 packings), so that the
chance of a claim for an effect that does not improve the fit stays at most alpha = 0.05 over
both looks (:func:`sequential_level`); the margin's test runs at the same level (a wrong
name, the runner-up really as good, is then claimed at most as often). The residual
carries no level to spend: more packings only measure it better.

**Only what the setup can show.** The gate's candidate and runner-up are taken from the
effects whose drags the mismatch test calls on at least :data:`SEEN` of the paired drags at
some magnitude of their table (:func:`shown`; the diagnosis's `detectability`). An effect
whose drags the test calls no more often than the null's, at every magnitude of its prior,
cannot be why this recording is a mismatch: the evidence of a mismatch is no likelier with it
than without it. It stays in the ranking (marked), and cannot block another effect as the
runner-up: on the calibration box the grain friction (0 of 12 drags called at 0.1-0.9; its
shift lies along the packings' own strength mode) was the candidate or the runner-up in 16 of
the 17 gated rolling-resistance diagnoses of both generators, and 11 of them ended
`unidentified`.

When 1 and 2 hold but 3 does not, pairs of the top effects are tried (the pair must pass 1,
beat the best single effect by the margin, and pass 3). Otherwise the outcome is
``unidentified``: the mismatch is located and the candidates are listed with their evidence,
but the physics is probably outside the effect library. ``none`` is kept for "no significant
mismatch" (decided before the gate).
"""
from __future__ import annotations

import math

import numpy as np

from . import effects as fx
from . import stats

MARGIN = 0.5  # the recording's position between the runner-up (-1) and the candidate (+1), at least
LOOKS = (4, 8)  # held-out packings at the first look and at the last (the budget)
# nominal one-sided level of each look's paired t-test; sequential_level(LOOK_ALPHA) <= 0.05
# (Pocock's constant level, found for the t-test at 4 and 8 packings: 0.0485 at 0.028, 0.0502
# at 0.029, 1e6 draws; the normal-theory value 0.0304 would give 0.0527 with the t-test)
LOOK_ALPHA = 0.028
# a failed condition is narrow when: the effect improves the held-out fit on average (log
# ratio > 0), the position reaches at least half of MARGIN, the residual's p at least a
# tenth of alpha
NARROW_MARGIN = MARGIN / 2
NARROW_RESIDUAL = stats.ALPHA / 10


SEEN = 0.5  # a magnitude the setup shows: the whole mismatch test calls at least this share of its drags


def seen(point: dict) -> bool:
    """Does the setup show this magnitude of an effect (one point of the detectability)?"""
    return point["packings"] > 0 and point["calls"] >= SEEN * point["packings"]


def shown(detect: dict | None) -> set[str] | None:
    """The physics the setup shows at some magnitude of some variant's table; None without a
    detectability (then every effect is a candidate)."""
    if not detect:
        return None
    return {fx.EFFECTS[name].physics for name, pts in detect["effects"].items() if any(seen(x) for x in pts)}


def units(sd: np.ndarray, loo: np.ndarray) -> np.ndarray:
    """The gate's unit of each feature: `sd` (the fit packings') times the feature's inflation
    in the baseline's LOO sample `loo` (:func:`intruder.diagnosis.stats.inflation`, >= 1)."""
    return np.asarray(sd, float) * stats.inflation(loo)


def distances(r: np.ndarray, X: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """d(p) = sum_f ((r_f - X[p, f]) / sd_f)^2 over features finite in both; `sd` the unit
    of each feature (:func:`units`)."""
    D = (np.asarray(r)[None, :] - X) / sd[None, :]
    return np.nansum(D * D, axis=1)


def separation(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> float:
    """The squared distance between the mean features of two candidates rerun on the same
    packings (rows of `a` and `b`), in units `u`, without the bias of their paired scatter:
    sum over features of mean(D)^2 - var(D) / h, D = (a - b) / u packing by packing (h
    packings; a feature missing on some packing is left out). Can be <= 0: the two are not
    told apart on these packings."""
    return stats.unbiased_length2((np.asarray(a, float) - np.asarray(b, float)) / np.asarray(u, float)[None, :])


def position(r: np.ndarray, a: np.ndarray, b: np.ndarray, u: np.ndarray) -> float:
    """Where the recording `r` lies on the axis from candidate b's held-out mean (-1) to
    candidate a's (+1): (|r - b|^2 - |r - a|^2) / |a - b|^2 over the features finite in all (a
    feature without a unit, one the baseline lacks, stays out, as in :func:`distances`), the
    means over the packings' rows and |a - b|^2 their :func:`separation`. NaN when the two are
    not told apart (separation <= 0)."""
    a, b, u = np.asarray(a, float), np.asarray(b, float), np.asarray(u, float)
    ok = np.isfinite(a).all(axis=0) & np.isfinite(b).all(axis=0) & np.isfinite(r) & np.isfinite(u) & (u > 0)
    sep = separation(a[:, ok], b[:, ok], u[ok])
    if not sep > 0:
        return float("nan")
    ma, mb = a[:, ok].mean(axis=0), b[:, ok].mean(axis=0)
    za, zb = (r[ok] - ma) / u[ok], (r[ok] - mb) / u[ok]
    return float((zb @ zb - za @ za) / sep)


def log_distance(r: np.ndarray, X: np.ndarray, sd: np.ndarray) -> float:
    """Mean over the held-out packings of log d(p): the held-out evidence of one candidate."""
    return float(np.mean(np.log(np.fmax(distances(r, X, sd), 1e-9))))


def judge(r: np.ndarray, sd: np.ndarray, before: np.ndarray, after: np.ndarray,
          runner: np.ndarray | None, loo: np.ndarray, alpha: float = LOOK_ALPHA) -> dict:
    """The three conditions for one candidate (module docstring). `before`, `after`, `runner`:
    feature rows on the same held-out packings (baseline, candidate, runner-up or None); `loo`
    the baseline's LOO sample (:func:`intruder.diagnosis.stats.loo_z`); `alpha` the level of
    the improvement and margin tests (each look's, :data:`LOOK_ALPHA`). The residual is judged
    at :data:`intruder.diagnosis.stats.ALPHA` whatever `alpha`: it spends no level, and a
    lower level would let a claim pass more easily at every look (judged at the look's level
    from c3d9986 on, a residual at p = 0.032-0.035 passed the gate while the variant veto, at
    ALPHA, had it outside). Distances are in :func:`units`; the residual test standardises by
    `sd` itself and applies the inflation in its tests."""
    u = units(sd, loo)
    d_before, d_after = distances(r, before, u), distances(r, after, u)
    improvement = stats.paired_improvement(d_before, d_after, alpha)
    if runner is None:
        margin = {"ratio": math.inf, "position": math.inf, "passed": True, "runner_up": None}
    else:
        d_run = distances(r, runner, u)
        lead = stats.paired_improvement(d_run, d_after, alpha)
        pos = position(np.asarray(r, float), after, runner, u)
        margin = {"ratio": lead["ratio"], "position": pos, "t": lead["t"], "critical": lead["critical"],
                  "significant": lead["significant"], "d_runner": d_run.tolist(),
                  "passed": bool(pos >= MARGIN and lead["significant"])}
    residual = stats.residual_within_null(r, after, sd, loo)
    return {"improvement": improvement, "margin": margin, "residual": residual,
            "d_before": d_before.tolist(), "d_after": d_after.tolist(),
            "passed": bool(improvement["significant"] and margin["passed"] and residual["within"])}


def sequential_level(alpha: float = LOOK_ALPHA, looks: tuple = LOOKS, draws: int = 400_000,
                     seed: int = 20261219) -> float:
    """The chance that an effect which does not improve the fit is claimed at any look: the
    paired t-test of each look at nominal `alpha`, on log ratios that are normal with mean 0,
    the later looks reusing the earlier packings (Monte Carlo, `draws` sequences)."""
    rng = np.random.default_rng(seed)
    y = rng.standard_normal((draws, looks[-1]))
    hit = np.zeros(draws, bool)
    for h in looks:
        x = y[:, :h]
        t = x.mean(axis=1) / (x.std(axis=1, ddof=1) / math.sqrt(h))
        hit |= t > stats.t_critical(alpha, h - 1)
    return float(hit.mean())


def borderline(record: dict) -> bool:
    """A failed gate record that more held-out packings could turn: every failed condition
    fails narrowly (the thresholds above); a clearly failed one ends the call."""
    if record["passed"]:
        return False
    imp, mar, res = record["improvement"], record["margin"], record["residual"]
    return bool(imp["mean_log_ratio"] > 0  # significant or not, it improves on average
                and (mar["passed"] or mar["position"] >= NARROW_MARGIN)
                and (res["within"] or res["p_bonferroni"] >= NARROW_RESIDUAL))


def choose_variant(within: list[bool], distance: list[float]) -> int:
    """The variant of one piece of physics to carry into the gate, from the variants in the
    fit packings' order (index 0 fitted best there): each one's held-out residual (within
    the null spread or not) and held-out log distance. The fit packings' choice stands unless
    the held-out packings veto it: its residual lies outside the null spread while another
    variant's lies within (then the nearest such variant). The held-out distance alone does
    not overrule the fit packings: two variants that both pass differ by noise there."""
    if within[0] or not any(within):
        return 0
    return min((i for i, w in enumerate(within) if w), key=lambda i: distance[i])


def outcome(single: dict, pair: dict | None) -> str:
    """'single', 'pair' or 'unidentified' from the gate records of the best single effect and,
    if tried, the best pair."""
    if single["passed"]:
        return "single"
    if pair is not None and pair["passed"]:
        return "pair"
    return "unidentified"


def needs_pair(single: dict) -> bool:
    """Pairs are tried when the best single effect is real (it improves the fit and beats the
    runner-up) but leaves a significant residual."""
    return bool(single["improvement"]["significant"] and single["margin"]["passed"]
                and not single["residual"]["within"])
