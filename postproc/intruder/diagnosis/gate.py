"""Stage 6 of the diagnosis: the claim gate.

An effect is *named* only when three things hold, all judged on packings the fit never saw
(the held-out packings), with the effect rerun there at its fitted value:

1. **It fits significantly better than the baseline.** Per held-out packing p,
   d(p) = sum over features of ((r - x(p)) / sd)^2 for the baseline drag and for the drag with
   the effect; a one-sided paired t-test on log(d_before / d_after) at alpha.
2. **It beats the runner-up by a margin** (:data:`MARGIN`): the two best effects of the
   ranking (made on the fit packings) are both rerun on the held-out packings, the one with
   the smaller held-out distance is the candidate, and the mean of log(d_other / d_candidate)
   must exceed log(MARGIN). A runner-up that explains nothing on the fit packings is beaten by
   default.
3. **What remains lies within the null spread**: the recording against the held-out drags
   with the effect is no longer a mismatch (:func:`intruder.diagnosis.stats.residual_within_null`).

When 1 and 2 hold but 3 does not, pairs of the top effects are tried (the pair must pass 1,
beat the best single effect by the margin, and pass 3). Otherwise the outcome is
``unidentified``: the mismatch is located and the candidates are listed with their evidence,
but the physics is probably outside the effect library. ``none`` is kept for "no significant
mismatch" (decided before the gate).
"""
from __future__ import annotations

import math

import numpy as np

from . import stats

MARGIN = 1.5  # held-out distance of the runner-up over the best's, at least


def distances(r: np.ndarray, X: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """d(p) = sum_f ((r_f - X[p, f]) / sd_f)^2 over features finite in both."""
    D = (np.asarray(r)[None, :] - X) / sd[None, :]
    return np.nansum(D * D, axis=1)


def log_distance(r: np.ndarray, X: np.ndarray, sd: np.ndarray) -> float:
    """Mean over the held-out packings of log d(p): the held-out evidence of one candidate."""
    return float(np.mean(np.log(np.fmax(distances(r, X, sd), 1e-9))))


def judge(r: np.ndarray, sd: np.ndarray, before: np.ndarray, after: np.ndarray,
          runner: np.ndarray | None, loo: np.ndarray, alpha: float = stats.ALPHA) -> dict:
    """The three conditions for one candidate (module docstring). `before`, `after`, `runner`:
    feature rows on the same held-out packings (baseline, candidate, runner-up or None); `loo`
    the baseline's LOO sample (:func:`intruder.diagnosis.stats.loo_z`)."""
    d_before, d_after = distances(r, before, sd), distances(r, after, sd)
    improvement = stats.paired_improvement(d_before, d_after, alpha)
    if runner is None:
        margin = {"ratio": math.inf, "passed": True, "runner_up": None}
    else:
        d_run = distances(r, runner, sd)
        m = float(np.mean(np.log(np.fmax(d_run, 1e-9) / np.fmax(d_after, 1e-9))))
        margin = {"ratio": math.exp(m), "passed": bool(m > math.log(MARGIN))}
    residual = stats.residual_within_null(r, after, sd, loo, alpha)
    return {"improvement": improvement, "margin": margin, "residual": residual,
            "d_before": d_before.tolist(), "d_after": d_after.tolist(),
            "passed": bool(improvement["significant"] and margin["passed"] and residual["within"])}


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
