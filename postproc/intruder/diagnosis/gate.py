"""The claim gate (the stage :func:`claim`, and its tests).

An effect is *named* only when three things hold, all judged on packings the fit never saw
(the held-out packings), with the effect rerun there at its fitted value:

1. **It fits significantly better than the baseline.** Per held-out packing p,
   d(p) = z' C^-1 z, z = (x(p) - r) / (sd s_f) per feature, for the baseline drag and for the
   drag with the effect; a one-sided paired t-test on log(d_before / d_after) at alpha. C is
   the features' correlation in the baseline's leave-one-out sample, shrunk towards the
   identity (:class:`Metric`): features that move together count as one direction. The
   unit of a feature (:func:`units`) is the fit packings' sd times its inflation s_f, the
   factor by which the baseline's leave-one-out sample of it is wider than Student's t
   (:func:`intruder.diagnosis.stats.inflation`): the scale on which the mismatch test and
   the residual test judge it. A heavy-tailed feature (the first loading's exponent, whose
   fit on a short first rise is ill-conditioned in some packings) then weighs in the distance
   as it does in those tests, instead of deciding it: with the plain sd, one such feature of
   one held-out packing gave d = 1270 of which 1132 was that feature (the rig's plain ramp on
   the tension channel).
2. **It beats every close competitor, by a margin and significantly**: the best effect of the
   ranking (made on the fit packings), the runner-up and every other of the first
   :data:`PAIR_CANDIDATES` that explains at least :data:`CLOSE` of what the best explains
   (:func:`competitors`) are all rerun on the held-out packings. The one the recording lies
   nearest, on the axis between its held-out mean and each other's, is the candidate
   (:func:`arbitrate`: the largest least position; the position below is negative for the
   other; two not told apart keep the fit packings' order; the full distances, where the
   features neither moves add their noise, chose the low-pass for the independent rig's chain
   compliance on the load cell alone). A third effect as close as the two must be beaten too:
   the own generator's light intruder (density 0.4, with the positions), whose three shown
   effects explain 0.32, 0.31 and 0.27 of the mismatch, is otherwise named after the first (the
   diameter) over the second, while its true effect ranks third. The margin over each competitor is
   where the recording lies on the axis between the two (:func:`position`): +1 at the
   candidate's held-out mean, -1 at the competitor's, 0 midway; it must be at least
   :data:`MARGIN`, and a one-sided paired t-test of log(d_other / d_candidate) against 0 must
   pass at the look's level, as the improvement's does, against every competitor (an
   intersection-union test: "some competitor is as good" is rejected only when each is, so
   each test keeps the look's level without a correction). The gate record keeps the binding
   competitor (a failing one, else the one at the least position) as the runner-up. The
   position, not the ratio of the two distances, measures the margin because the
   features that neither effect changes, or that both leave equally far from the recording
   (a rig that differs from the model in ways no effect names), add the same amount to both
   distances: they drive the ratio towards 1 whatever the lead, and cancel from the
   position (where the baseline's packings do not scatter them together with the features the
   two move: through the correlation an offset on one feature tells what to expect of those
   it moves with). On the independent rig's rolling resistance with the spin channel the
   candidate's distances were 311-517 and the runner-up's 377-764 (ratio 1.22, t 3.06 on 8
   packings, measured with the plain sum of squares as the distance) while the recording lay at
   0.94 on the axis between them. The held-out packings both choose the
   candidate and measure its lead, so a lead carried by one or two of four packings (the own
   generator's subtle rolling resistance, to which the gain was nearer than the rolling
   resistance by 1.84, 3.10, 0.83 and 1.98 on its four) is not evidence for the name. A
   runner-up that explains nothing on the fit packings is beaten by default.
3. **What remains lies within the null spread**: the recording against the held-out drags
   with the effect is no longer a mismatch (:func:`intruder.diagnosis.stats.residual_within_null`).

**Sequential looks.** A call that fails only narrowly (:func:`borderline`: every failed
condition near its bar, as when two candidates are close and the margin's lead is not yet
significant) is not decided on four packings: four more packings the fit never saw are added
and the gate is judged again on all eight (:data:`LOOKS`); that is the budget. Because the
claim may then be made at either of two looks, the improvement test of each look runs at the
nominal level :data:`LOOK_ALPHA` (Pocock's design, with the level set for the paired t-test at
4 and 8 packings), so that the chance of a claim for an effect that does not improve the fit
stays at most alpha = 0.05 over both looks (:func:`sequential_level`); the margin's test runs
at the same level (a wrong name, the runner-up really as good, is then claimed at most as
often). The residual carries no level to spend: more packings only measure it better. A third
look (12 packings, at Pocock's 0.0215) makes the gate more decisive, not more right: a wrong
fit of the true effect is then outvoted as consistently as a right one (the own generator's
40 Hz low-pass on the 0.6 m box, fitted at 13 Hz on four fit packings, was named chain
compliance on the third look, `unidentified` on two).

**Only what the setup can show.** The gate's candidate and its competitors are taken from the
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
import time
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np

from . import effects as fx
from . import fit, stats
from .ensemble import HELDOUT, Ensemble, baseline
from .mismatch import MismatchTest
from .observation import Observation, feature_matrix
from .ranking import Ranking

MARGIN = 0.5  # the recording's position between the runner-up (-1) and the candidate (+1), at least
LOOKS = (
    HELDOUT,
    2 * HELDOUT,
)  # held-out packings at the first look and at the last (the budget): 4, 8
# nominal one-sided level of each look's paired t-test; sequential_level(LOOK_ALPHA) <= 0.05
# (Pocock's constant level, found for the t-test at 4 and 8 packings: 0.0485 at 0.028, 0.0502
# at 0.029, 1e6 draws; the normal-theory value 0.0304 would give 0.0527 with the t-test)
LOOK_ALPHA = 0.028
# a failed condition is narrow when: the effect improves the held-out fit on average (log
# ratio > 0), the position reaches at least half of MARGIN, the residual's p at least a
# tenth of alpha
NARROW_MARGIN = MARGIN / 2
NARROW_RESIDUAL = stats.ALPHA / 10
PAIR_CANDIDATES = 4  # pairs are formed from the best this many single effects
# a shown effect among the first PAIR_CANDIDATES that explains at least this share of what the
# best explains is rerun and must be beaten too (the runner-up is, whenever it explains anything)
CLOSE = 0.5


SEEN = 0.5  # a magnitude the setup shows: the whole mismatch test calls at least this share of its drags


def seen(point: dict) -> bool:
    """Does the setup show this magnitude of an effect (one point of the detectability)?"""
    return point["packings"] > 0 and point["calls"] >= SEEN * point["packings"]


def shown(detect: dict | None) -> set[str] | None:
    """The physics the setup shows at some magnitude of some variant's table; None without a
    detectability (then every effect is a candidate)."""
    if not detect:
        return None
    return {
        fx.EFFECTS[name].physics
        for name, pts in detect["effects"].items()
        if any(seen(x) for x in pts)
    }


def units(sd: np.ndarray, loo: np.ndarray) -> np.ndarray:
    """The gate's unit of each feature: `sd` (the fit packings') times the feature's inflation
    in the baseline's LOO sample `loo` (:func:`intruder.diagnosis.stats.inflation`, >= 1)."""
    return np.asarray(sd, float) * stats.inflation(loo)


@dataclass(frozen=True)
class Metric:
    """The gate's distance from the recording `r`: z = (x - r) / u per feature (`u`:
    :func:`units`), over the features `use` (finite in the recording and in every row the gate
    compares, with a unit), and d = z' C^-1 z with C the features' correlation in the
    baseline's LOO sample, shrunk towards the identity
    (:func:`intruder.diagnosis.stats.shrunk_correlation`). Features that move together (the
    level's mean, percentiles and windows) then count as the one direction they are, instead
    of once each: with the plain sum, six level features outvoted the lowest tension's one
    (the own generator's chain compliance on the load cell alone). Built by :func:`metric`."""

    r: np.ndarray
    u: np.ndarray
    C: np.ndarray
    use: np.ndarray

    def restrict(self, *arrays: np.ndarray) -> "Metric":
        """The metric over the features finite in every row of `arrays` too: the same
        features for every distance of one comparison."""
        use = self.use.copy()
        for X in arrays:
            use &= np.isfinite(np.atleast_2d(np.asarray(X, float))).all(axis=0)
        return Metric(self.r, self.u, self.C, use)

    def z(self, X: np.ndarray) -> np.ndarray:
        """Rows of features -> (x - r) / u over `use`."""
        X = np.atleast_2d(np.asarray(X, float))
        return (X[:, self.use] - self.r[self.use]) / self.u[self.use]

    def white(self, X: np.ndarray) -> np.ndarray:
        """Rows of features -> L^-1 z, L the Cholesky factor of C over `use`: the coordinates in
        which the distance is the plain sum of squares."""
        L = np.linalg.cholesky(self.C[np.ix_(self.use, self.use)])
        return np.linalg.solve(L, self.z(X).T).T

    def distances(self, X: np.ndarray) -> np.ndarray:
        """d(p) = z(p)' C^-1 z(p) for each row p of `X`."""
        W = self.white(X)
        return np.sum(W * W, axis=1)

    def terms(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Each feature's term of :meth:`position` (NaN outside `use`; all NaN when the two are
        not told apart): (zb_f (C^-1 zb)_f - za_f (C^-1 za)_f) / |a - b|^2, za and zb the
        recording's z from each candidate's held-out mean; positive where the feature places
        the recording towards a. They sum to the position."""
        terms = np.full(self.r.shape, np.nan)
        sep = stats.unbiased_length2(self.white(a) - self.white(b))
        if not (sep > 0 and self.use.any()):
            return terms
        P = np.linalg.inv(self.C[np.ix_(self.use, self.use)])
        za = -self.z(np.asarray(a, float).mean(axis=0))[0]
        zb = -self.z(np.asarray(b, float).mean(axis=0))[0]
        terms[self.use] = (zb * (P @ zb) - za * (P @ za)) / sep
        return terms

    def position(self, a: np.ndarray, b: np.ndarray) -> float:
        """Where the recording lies on the axis from candidate b's held-out mean (-1) to
        candidate a's (+1): (|r - b|^2 - |r - a|^2) / |a - b|^2 in this metric, the means over
        the packings' rows (of `a` and `b`, the same packings) and |a - b|^2 their squared
        distance without the bias of their paired scatter (:func:`separation`). NaN when the
        two are not told apart (separation <= 0)."""
        terms = self.terms(a, b)
        return float(np.nansum(terms)) if np.isfinite(terms).any() else float("nan")


def uncorrelated(r: np.ndarray, u: np.ndarray) -> Metric:
    """The :class:`Metric` without correlations (C the identity): d the plain sum over the
    features of ((x - r) / u)^2."""
    r, u = np.asarray(r, float), np.asarray(u, float)
    return Metric(r, u, np.eye(len(r)), np.isfinite(r) & np.isfinite(u) & (u > 0))


def metric(r: np.ndarray, sd: np.ndarray, loo: np.ndarray) -> Metric:
    """The gate's :class:`Metric` for the recording `r`, the fit packings' `sd` and the
    baseline's LOO sample `loo` (its inflation sets the units, its columns' shrunk correlation
    C)."""
    r = np.asarray(r, float)
    u = units(sd, loo)
    use = np.isfinite(r) & np.isfinite(u) & (u > 0)
    C = np.eye(len(r))
    C[np.ix_(use, use)] = stats.shrunk_correlation(np.asarray(loo, float)[:, use])
    return Metric(r, u, C, use)


def separation(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> float:
    """The squared distance between the mean features of two candidates rerun on the same
    packings (rows of `a` and `b`), in units `u`, without the bias of their paired scatter:
    sum over features of mean(D)^2 - var(D) / h, D = (a - b) / u packing by packing (h
    packings; a feature missing on some packing is left out). Can be <= 0: the two are not
    told apart on these packings. (:class:`Metric` takes it in its whitened coordinates.)"""
    return stats.unbiased_length2(
        (np.asarray(a, float) - np.asarray(b, float)) / np.asarray(u, float)[None, :]
    )


POINTERS = 6  # the features whose terms of the position the gate record keeps, largest first


def pointers(names: Sequence[str], m: Metric, a: np.ndarray, b: np.ndarray) -> list[dict]:
    """The :data:`POINTERS` features that place the recording most strongly between candidate
    `a` and runner-up `b` (:meth:`Metric.terms`, largest in size first): their name, term,
    the recording's value and each candidate's held-out mean. What a user reads to see which
    part of the trace points to which effect when the margin is narrow."""
    terms = m.terms(a, b)
    ma, mb = np.asarray(a, float).mean(axis=0), np.asarray(b, float).mean(axis=0)
    idx = [i for i in np.argsort(-np.abs(np.nan_to_num(terms))) if np.isfinite(terms[i])]
    return [
        {
            "feature": str(names[i]),
            "term": float(terms[i]),
            "recording": float(m.r[i]),
            "candidate": float(ma[i]),
            "runner_up": float(mb[i]),
        }
        for i in idx[:POINTERS]
    ]


def log_distance(m: Metric, X: np.ndarray) -> float:
    """Mean over the held-out packings of log d(p) (:class:`Metric`): the held-out evidence of
    one candidate."""
    return float(np.mean(np.log(np.fmax(m.restrict(X).distances(X), 1e-9))))


def judge(
    r: np.ndarray,
    sd: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    rivals: Mapping[str, np.ndarray],
    loo: np.ndarray,
    alpha: float = LOOK_ALPHA,
) -> dict:
    """The three conditions for one candidate (module docstring). `before`, `after`: feature
    rows on the same held-out packings (baseline, candidate); `rivals` {competitor: its rows
    there}, empty for none; `loo` the baseline's LOO sample
    (:func:`intruder.diagnosis.stats.loo_z`); `alpha` the level of the improvement and margin
    tests (each look's, :data:`LOOK_ALPHA`). The margin must hold against every rival; its
    record is the binding rival's (a failing one, else the least position: ``runner_up``) with
    every rival's under ``rivals``. The residual is judged at
    :data:`intruder.diagnosis.stats.ALPHA` whatever `alpha`: it spends no level, and a lower
    level would let a claim pass more easily at every look (and disagree with the variant veto,
    which judges the same residual at ALPHA). Distances are the gate's :class:`Metric` (units and
    the LOO sample's shrunk correlation) over the features finite in every row compared; the
    residual test standardises by `sd` itself and applies the inflation in its tests."""
    m = metric(r, sd, loo).restrict(before, after, *rivals.values())
    d_before, d_after = m.distances(before), m.distances(after)
    improvement = stats.paired_improvement(d_before, d_after, alpha)
    each = []
    for name, rows in rivals.items():
        d_run = m.distances(rows)
        lead = stats.paired_improvement(d_run, d_after, alpha)
        pos = m.position(after, rows)
        each.append(
            {
                "runner_up": name,
                "ratio": lead["ratio"],
                "position": pos,
                "t": lead["t"],
                "critical": lead["critical"],
                "significant": lead["significant"],
                "d_runner": d_run.tolist(),
                "passed": bool(pos >= MARGIN and lead["significant"]),
            }
        )
    if not each:
        margin = {"ratio": math.inf, "position": math.inf, "passed": True, "runner_up": None}
    else:
        binding = min(
            each,
            key=lambda x: (x["passed"], x["position"] if np.isfinite(x["position"]) else -1e300),
        )
        margin = {
            **binding,
            "passed": all(x["passed"] for x in each),
            "rivals": [{k: v for k, v in x.items() if k != "d_runner"} for x in each],
        }
    residual = stats.residual_within_null(r, after, sd, loo)
    return {
        "improvement": improvement,
        "margin": margin,
        "residual": residual,
        "d_before": d_before.tolist(),
        "d_after": d_after.tolist(),
        "passed": bool(improvement["significant"] and margin["passed"] and residual["within"]),
    }


def competitors(cands: Sequence[dict]) -> list[dict]:
    """The ranked entries rerun beside the best, `cands[0]`, and judged against it: the
    runner-up if it explains anything, and every other of the first :data:`PAIR_CANDIDATES`
    that explains at least :data:`CLOSE` of what the best explains."""
    top = cands[0]["explained"]
    return [
        x
        for i, x in enumerate(cands[1:PAIR_CANDIDATES])
        if x["explained"] > 0 and (i == 0 or x["explained"] >= CLOSE * top)
    ]


def arbitrate(m: Metric, rows: Sequence[np.ndarray]) -> int:
    """Which of the effects rerun on the held-out packings (`rows`, in the fit packings'
    order) is the candidate: the one whose least :func:`position` against the others is
    largest, a pair not told apart (NaN) counting as level (0), ties to the fit packings'
    order. With two it is the one the recording lies nearer on the axis between them; with more,
    the one nearer than each other where there is one (the position is antisymmetric). `m`
    measures (:class:`Metric`), over the features finite in every row."""
    m = m.restrict(*rows)
    worst = [
        min(
            (float(np.nan_to_num(m.position(a, b), nan=0.0)) for j, b in enumerate(rows) if j != i),
            default=0.0,
        )
        for i, a in enumerate(rows)
    ]
    return int(np.argmax(worst))


def sequential_level(
    alpha: float = LOOK_ALPHA, looks: tuple = LOOKS, draws: int = 400_000, seed: int = 20261219
) -> float:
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
    return bool(
        imp["mean_log_ratio"] > 0  # significant or not, it improves on average
        and (mar["passed"] or mar["position"] >= NARROW_MARGIN)
        and (res["within"] or res["p_bonferroni"] >= NARROW_RESIDUAL)
    )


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
    return bool(
        single["improvement"]["significant"]
        and single["margin"]["passed"]
        and not single["residual"]["within"]
    )


# ------------------------------------------------------------------------ the gate as a stage


@dataclass(frozen=True)
class Rerun:
    """Effects rerun on held-out packings: `items` ((effect name, value), ...), the drags
    behind them (`series`: the deck effects' drags, or the baseline's when only chain effects
    are in `items`), the chain effects applied to them (`chain`, [(Effect, value)]) and the
    features that gives (`rows`, one per packing)."""

    items: tuple
    series: tuple
    chain: tuple
    rows: np.ndarray


@dataclass(frozen=True)
class GateResult:
    """The claim gate's outcome: `record` (what ``diagnosis.json`` holds under ``gate``: the
    single effect's and the pair's conditions, the pairs fitted, the looks, the outcome);
    `ensemble` with the baseline drags of the packings the later looks added; `heldout` the
    held-out packings of the last look and `before` the baseline's features there; `reruns`
    {effect, or "a+b" for a pair: its :class:`Rerun` at the last look}; `seconds`."""

    record: dict
    ensemble: Ensemble
    heldout: tuple[int, ...]
    before: np.ndarray
    reruns: Mapping[str, Rerun]
    seconds: float = 0.0

    @property
    def outcome(self) -> str:
        return self.record["outcome"]

    @property
    def judged(self) -> Rerun | None:
        """The rerun the outcome rests on: the pair's when a pair is named, else the single
        candidate's (named or not); None when no candidate was rerun."""
        if self.outcome == "pair":
            return self.reruns["+".join(self.record["pair"]["effects"])]
        single = self.record.get("single")
        return None if single is None else self.reruns[single["effect"]]


def candidates(ranking: Ranking, detect: dict | None) -> list[dict]:
    """The ranked entries the gate may name: those of the physics the set-up shows (:func:`shown`)."""
    seen_physics = shown(detect)
    return [x for x in ranking.entries if seen_physics is None or x["physics"] in seen_physics]


def rerun(
    sim, obs: Observation, ensemble: Ensemble, heldout: Sequence[int], items, base: dict
) -> Rerun:
    """`items` [(Effect, value), ...] on the `heldout` packings: the deck effects' drags (one
    more drag each, or the cache's), the chain effects applied to them exactly."""
    deck = fx.deck_of([(e, v) for e, v in items if e.kind == "deck"], base)
    chain = [(e, v) for e, v in items if e.kind == "chain"]
    heldout = list(heldout)
    series = sim.drags([(p, deck) for p in heldout]) if deck else ensemble.drags(heldout)
    return Rerun(
        tuple((e.name, v) for e, v in items),
        tuple(series),
        tuple(chain),
        feature_matrix(obs, series, heldout, chain),
    )


def pick_variant(
    sim,
    obs: Observation,
    ensemble: Ensemble,
    heldout: Sequence[int],
    ranking: Ranking,
    entry: dict,
    loo: np.ndarray,
    base: dict,
    log: Callable,
) -> tuple[dict, Rerun]:
    """The variant of `entry`'s physics that the held-out packings support: each variant,
    fitted on the fit packings, is rerun on the held-out ones (chain variants: no drag);
    the fit packings' best variant stands unless its residual there lies outside the null
    spread while another's lies within (:func:`choose_variant`). The fit packings' chi2 ranks
    the variants but cannot veto one: variants of one physics fit the level and the spread
    alike and differ in a feature or two (a 2nd-order filter's drop shape), which the
    residual test is made to see."""
    family = ranking.variants.get(entry.get("physics"))
    if not family:
        return entry, rerun(
            sim, obs, ensemble, heldout, [(fx.EFFECTS[entry["effect"]], entry["value"])], base
        )
    within, distance, runs = [], [], []
    for y in family:  # the fit packings' order: family[0] is `entry`
        runs.append(
            rerun(sim, obs, ensemble, heldout, [(fx.EFFECTS[y["effect"]], y["value"])], base)
        )
        within.append(
            bool(stats.residual_within_null(obs.r, runs[-1].rows, ranking.sd_fit, loo)["within"])
        )
        distance.append(log_distance(metric(obs.r, ranking.sd_fit, loo), runs[-1].rows))
        log(
            f"diagnose: gate, variant {y['effect']} {y['value']:.3g}: residual within the "
            f"null spread {'yes' if within[-1] else 'no'}, held-out log distance {distance[-1]:.2f}"
        )
    i = choose_variant(within, distance)
    return {**family[i], "variants": entry.get("variants")}, runs[i]


def pair_mean(obs: Observation, ensemble: Ensemble, ranking: Ranking, tables: Mapping, pair: dict):
    """mean_at(v1, v2) for a pair: chain effects applied exactly to the fit packings' drags,
    deck effects as their interpolated fingerprint shifts."""
    effs = [fx.EFFECTS[n] for n in pair["effects"]]
    fit_packings = ensemble.fit_packings

    def mean_at(v1, v2):
        chain = [(e, v) for e, v in zip(effs, (v1, v2)) if e.kind == "chain"]
        mu = (
            stats.colmean(feature_matrix(obs, ensemble.drags(fit_packings), fit_packings, chain))
            if chain
            else ranking.mean_fit.copy()
        )
        for e, v in zip(effs, (v1, v2)):
            if e.kind == "deck":
                mu = mu + fit.interp_shift(tables[e.name], fx.fit_coordinate(e, v))
        return mu

    return mean_at


def look(
    sim,
    obs: Observation,
    tested: MismatchTest,
    ranking: Ranking,
    cands: list[dict],
    ensemble: Ensemble,
    heldout: Sequence[int],
    before: np.ndarray,
    base: dict,
    log: Callable,
) -> tuple[dict, dict]:
    """One look of the gate on the `heldout` packings (`before`: the baseline's features
    there): the record {single, pairs, pair, outcome} and the reruns {label: Rerun}."""
    loo, r, sd_fit = tested.loo, obs.r, ranking.sd_fit
    m = metric(r, sd_fit, loo)
    entries, runs = [], []
    for k, x in enumerate([cands[0]] + competitors(cands)):
        who = ("", "runner-up ", "close competitor ")[min(k, 2)]
        log(f"diagnose: gate, {who}{x['effect']} rerun on held-out packings {list(heldout)}")
        e, run = pick_variant(sim, obs, ensemble, heldout, ranking, x, loo, base, log)
        entries.append(e)
        runs.append(run)
    reruns = {e["effect"]: run for e, run in zip(entries, runs)}
    # the held-out packings arbitrate: the fit packings ranked the effects, the packings the
    # fit never saw decide which one is the candidate (:func:`arbitrate`; features neither
    # moves, and no moved one scatters with, cancel from the positions, where they add noise to
    # the distances)
    w = arbitrate(m, [x.rows for x in runs])
    best, after = entries[w], runs[w]
    rivals = {e["effect"]: run.rows for i, (e, run) in enumerate(zip(entries, runs)) if i != w}
    single = judge(r, sd_fit, before, after.rows, rivals, loo)
    single["effect"], single["value"] = best["effect"], best["value"]
    if rivals:
        single["margin"]["pointers"] = pointers(
            obs.names,
            m.restrict(before, after.rows, *rivals.values()),
            after.rows,
            rivals[single["margin"]["runner_up"]],
        )
    out = {"single": single, "pairs": [], "pair": None}
    if needs_pair(single):
        effs = [fx.EFFECTS[x["effect"]] for x in cands[:PAIR_CANDIDATES] if x["explained"] > 0]
        tables = tested.fingerprints.tables
        pairs = fit.fit_pairs(effs, r, ranking.mean_fit, sd_fit, tables)
        if pairs:
            pairs[0] = fit.refine_pair(
                pairs[0], r, sd_fit, pair_mean(obs, tested.ensemble, ranking, tables, pairs[0])
            )
        out["pairs"] = pairs[:5]
        if pairs:
            pb = pairs[0]
            log(f"diagnose: gate, pair {' + '.join(pb['effects'])} rerun on the held-out packings")
            both = rerun(
                sim,
                obs,
                ensemble,
                heldout,
                [(fx.EFFECTS[n], v) for n, v in zip(pb["effects"], pb["values"])],
                base,
            )
            reruns["+".join(pb["effects"])] = both
            pj = judge(r, sd_fit, before, both.rows, {best["effect"]: after.rows}, loo)
            pj["effects"], pj["values"] = pb["effects"], pb["values"]
            out["pair"] = pj
    out["outcome"] = outcome(single, out["pair"])
    return out, reruns


def claim(
    sim,
    obs: Observation,
    tested: MismatchTest,
    ranking: Ranking,
    detect: dict | None,
    base: dict,
    log: Callable = print,
) -> GateResult:
    """The claim gate on the tested ensemble's held-out packings (module docstring), with the
    candidates the set-up shows (:func:`candidates`), judged at the looks of :data:`LOOKS`: a
    narrowly failed call on the first look's held-out packings is judged again with more
    (:func:`borderline`), their baseline drags simulated (numbered after every packing used)."""
    t0 = time.monotonic()
    ensemble = tested.ensemble
    heldout = tuple(ensemble.heldout)
    before = tested.X[-HELDOUT:]
    cands = candidates(ranking, detect)
    if not (cands and cands[0]["explained"] > 0):
        log("diagnose: no effect this setup shows explains the mismatch")
        record = {
            "outcome": "unidentified",
            "single": None,
            "pair": None,
            "pairs": [],
            "looks": [],
            "reason": "no effect the setup shows explains the mismatch",
        }
        return GateResult(
            record, ensemble, heldout, before, MappingProxyType({}), time.monotonic() - t0
        )
    looks = []
    while True:
        out, reruns = look(sim, obs, tested, ranking, cands, ensemble, heldout, before, base, log)
        s = out["single"]
        looks.append(
            {
                "heldout": list(heldout),
                "outcome": out["outcome"],
                "effect": s["effect"],
                "t": s["improvement"]["t"],
                "critical": s["improvement"]["critical"],
                "margin": s["margin"]["ratio"],
                "margin_t": s["margin"].get("t"),
                "margin_position": s["margin"]["position"],
                "residual_p": s["residual"]["p_bonferroni"],
            }
        )
        last = len(heldout) >= LOOKS[-1]
        narrow = out["outcome"] == "unidentified" and (
            borderline(s) or (out["pair"] is not None and borderline(out["pair"]))
        )
        if last or not narrow:
            if narrow:
                log(
                    f"diagnose: gate still borderline at the budget of {LOOKS[-1]} held-out packings"
                )
            break
        # the next look: held-out packings up to the next of LOOKS, numbered after every
        # packing used so far, with their baseline drags
        h = len(heldout)
        first = ensemble.n + h - HELDOUT
        new = list(range(first, first + next(n for n in LOOKS if n > h) - h))
        log(
            f"diagnose: gate borderline on {h} held-out packings; adding packings {new[0]}-{new[-1]}"
        )
        ensemble = baseline(sim, new, ensemble, log=lambda *a: None)
        heldout = heldout + tuple(new)
        before = np.vstack([before, feature_matrix(obs, ensemble.drags(new), new)])
    out["looks"] = looks
    return GateResult(
        out, ensemble, heldout, before, MappingProxyType(reruns), time.monotonic() - t0
    )
