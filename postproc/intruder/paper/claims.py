"""The paper's statements as a table of claims, each checked against a study by a stated rule.

A :class:`Claim` is one statement of the paper (Sections 2.2.3-5; each counted once, with
every section that makes it), a *measure* (a function of a :class:`View` of the study) and a
*rule* (a function from the measured value to a verdict: "reproduced", "partly" or "not
reproduced"), with a sentence saying what would make it fail. A statement the study cannot
check says why ("cannot be checked"); one whose cases or columns the study lacks is "not
tested", with the reason. Nothing is retargeted: a claim about k = 0.1 kN/m needs that case.

**One reading per quantity**, fixed from the paper's text and physics before any outcome
(docs/claims.md): the force on the intruder is Eq. 4, the sum of the contact forces on it
(``f_intr_x_N``); the work done on the intruder in Eq. 7 is the change of its kinetic and
potential energy, so W_bulk / W_spring is the share of the spring's work the intruder passes
on through its contacts (``w_bulk_fraction``). The other readings of compute intruder/work
(Eq. 7 taken literally, the dashpot part of F_intr, the force on its neighbours, the
dissipation at its contacts) are in :data:`SENSITIVITY`, a table of their own that is not part
of the tally.

**Values and spread.** A measure is evaluated on the study's case means (the paper's
averages over packings: its value) and on each packing alone; the sd of the per-packing
values is the spread. The verdict is the rule at the value; the *spread* column says
"spread could flip" when the rule at value - sd or at value + sd differs (two-sided),
"robust" when neither does, "n = 1" with one packing. A ratio whose denominator is within its
spread of 0 is "not tested". Trends are shares of neighbouring pairs (along the drag rate or
the stiffness) that move the claimed way.

    table = evaluate(Evidence(drags=measures))      # one row per claim
    tally(table)                                    # counts per verdict
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from ..tables import markdown

NAN = float("nan")
REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
NOT_TESTED, CANNOT = "not tested", "cannot be checked"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_TESTED, CANNOT)
TREND_OK, TREND_PARTLY = 0.9, 0.6
ARGMAX_TOL = 0.05  # ties: within 5 % of the extreme counts as the extreme

# Table 2 of the paper
K01, K1, K10, K100 = 100.0, 1000.0, 10000.0, 100000.0
STIFFNESSES = (K01, K1, K10, K100)
RATES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)


class NotTestable(Exception):
    """The study cannot give this measure; the message says why."""


# ---------------------------------------------------------------------------------------
# the evidence and its views


@dataclass(frozen=True)
class Evidence:
    """What a study gives the claims. `drags`: one row per drag (K, V, packing and the
    measures of intruder.measures.run_measures); `calibration`: one row per calibration
    drag (packing and measures); `figure5`: one row per Fig. 5 drag (packing, the front share
    of the strong chains at rest and moving, the largest chain force); `packings`: one row per
    settled packing (its settle.txt); `calibration_packings` the same for the calibration box."""

    drags: pd.DataFrame
    calibration: pd.DataFrame | None = None
    figure5: pd.DataFrame | None = None
    packings: pd.DataFrame | None = None
    calibration_packings: pd.DataFrame | None = None

    def packing_ids(self) -> list:
        ids: set = set()
        for df in self._tables():
            if df is not None and "packing" in df:
                ids |= set(df["packing"].dropna())
        return sorted(ids)

    def _tables(self):
        return (
            self.drags,
            self.calibration,
            self.figure5,
            self.packings,
            self.calibration_packings,
        )

    def view(self, packing=None) -> "View":
        """The case means over packings (packing None) or one packing's values."""

        def pick(df):
            if df is None or df.empty:
                return None
            if packing is None:
                return df
            return df[df["packing"] == packing] if "packing" in df else None

        spread = _case_sds(self.drags)
        return View(
            pick(self.drags),
            pick(self.calibration),
            pick(self.figure5),
            pick(self.packings),
            pick(self.calibration_packings),
            one_packing=packing is not None,
            sds=spread,
        )


def _case_sds(drags: pd.DataFrame | None) -> dict:
    """The sd over packings of every measure, per case: the spread (whatever the view)."""
    if drags is None or drags.empty:
        return {}
    return {kv: row for kv, row in _numeric(drags).groupby(["K", "V"]).std(ddof=1).iterrows()}


def _numeric(df: pd.DataFrame) -> pd.DataFrame:
    out = df.drop(columns=[c for c in ("packing", "key") if c in df])
    for c in out.columns:
        if out[c].dtype == bool:
            out[c] = out[c].astype(float)
    return out.apply(pd.to_numeric, errors="coerce")


class View:
    """Case values of a study: means over packings (and their sd), or one packing's."""

    def __init__(
        self, drags, calibration, figure5, packings, calibration_packings, one_packing, sds
    ):
        self.one_packing = one_packing
        self._mean, self._sd = {}, sds
        if drags is not None and len(drags):
            self._mean = {
                kv: row for kv, row in _numeric(drags).groupby(["K", "V"]).mean().iterrows()
            }
        self._sets = {
            "calibration": calibration,
            "figure5": figure5,
            "packings": packings,
            "calibration_packings": calibration_packings,
        }

    # -- the parametric study -------------------------------------------------------------
    def has(self, k, v) -> bool:
        return (float(k), float(v)) in self._mean

    def get(self, k, v, col) -> float:
        """A case's value of `col` (NotTestable when the study lacks the case or column)."""
        key = (float(k), float(v))
        if key not in self._mean:
            raise NotTestable(f"the study has no case (k = {k / 1000:g} kN/m, v = {v:g} m/s)")
        row = self._mean[key]
        if col not in row.index:
            raise NotTestable(f"the study has no measure {col}")
        return float(row[col])

    def sd(self, k, v, col) -> float:
        """The sd over the study's packings of a case's `col` (NaN with one packing)."""
        row = self._sd.get((float(k), float(v)))
        return float(row[col]) if row is not None and col in row.index else NAN

    def table(self, col, ks=STIFFNESSES, vs=RATES) -> pd.DataFrame:
        """`col` over the cases ks x vs (rows K, columns V); NotTestable for a missing case."""
        return pd.DataFrame(
            [[self.get(k, v, col) for v in vs] for k in ks], index=list(ks), columns=list(vs)
        )

    # -- the other sets: means over their rows (one packing: its row) ---------------------
    def value(self, name, col) -> float:
        df = self._sets.get(name)
        if df is None or df.empty:
            raise NotTestable(f"the study has no {name.replace('_', ' ')}")
        if col not in df:
            raise NotTestable(f"the {name.replace('_', ' ')} have no measure {col}")
        x = pd.to_numeric(df[col], errors="coerce")
        return float(x.mean())


# ---------------------------------------------------------------------------------------
# measures: small functions of a view


def ratio(view: View, num: tuple, den: tuple) -> float:
    """view.get(*num) / view.get(*den); NotTestable when the denominator is within its
    packing spread of 0 (or 0)."""
    a, b = view.get(*num), view.get(*den)
    sb = view.sd(*den)
    if b == 0 or (np.isfinite(sb) and abs(b) <= sb):
        raise NotTestable(
            f"the denominator {den[2]} at (k = {den[0] / 1000:g} kN/m, v = {den[1]:g} m/s) "
            f"is {b:.3g} ± {sb:.2g}: within its spread of 0"
        )
    return a / b


def trend(view: View, col, along, increasing=True, ks=STIFFNESSES, vs=RATES) -> float:
    """Share of neighbouring pairs along 'V' or 'K' (within each value of the other) whose
    `col` moves the claimed way."""
    t = view.table(col, ks, vs).to_numpy(dtype=float)
    d = np.diff(t, axis=1 if along == "V" else 0)
    d = d[np.isfinite(d)]
    if not len(d):
        raise NotTestable(f"no pair of cases with {col}")
    return float(np.mean(d > 0 if increasing else d < 0))


def extreme_share(view: View, col, target_k, vs, largest=True, ks=STIFFNESSES) -> float:
    """Share of the rates `vs` at which k = target_k has the largest (smallest) `col`, within
    ARGMAX_TOL of the extreme (ties count)."""
    t = view.table(col, ks, vs)
    hits = []
    for v in vs:
        col_v = t[v].to_numpy(dtype=float)
        best = col_v.max() if largest else col_v.min()
        x = float(t.loc[target_k, v])
        gap = (best - x) if largest else (x - best)
        hits.append(gap <= ARGMAX_TOL * abs(best))
    return float(np.mean(hits))


def k_spread(view: View, col, vs, ks=STIFFNESSES) -> float:
    """Mean over the rates `vs` of (max - min) / mean of `col` across the stiffnesses."""
    t = view.table(col, ks, vs).to_numpy(dtype=float)
    return float(np.mean((t.max(axis=0) - t.min(axis=0)) / np.abs(t.mean(axis=0))))


def cases_mean(view: View, col, ks=STIFFNESSES, vs=RATES, scale=None) -> float:
    t = view.table(col, ks, vs)
    if scale == "V":
        t = t / np.array(vs)[None, :]
    a = t.to_numpy(dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")  # none measured: NaN, NotTestable next


def _finite(x: float, what: str) -> float:
    if not np.isfinite(x):
        raise NotTestable(f"{what} is not defined in this study")
    return x


# ---------------------------------------------------------------------------------------
# rules


@dataclass(frozen=True)
class Rule:
    """value -> verdict, and the rule in words; `kind` says how the value reads: a number,
    a share (shown in %) or a count of conditions met."""

    text: str
    fn: Callable[[float], str]
    kind: str = "number"

    def __call__(self, x: float) -> str:
        return self.fn(x)


def band(ok_lo, ok_hi, partly_lo=None, partly_hi=None, fmt="{:g}") -> Rule:
    partly_lo = ok_lo if partly_lo is None else partly_lo
    partly_hi = ok_hi if partly_hi is None else partly_hi
    f = fmt.format
    text = f"{f(ok_lo)}-{f(ok_hi)}"
    if (partly_lo, partly_hi) != (ok_lo, ok_hi):
        text += f"; partly {f(partly_lo)}-{f(partly_hi)}"

    def fn(x):
        if ok_lo <= x <= ok_hi:
            return REPRODUCED
        return PARTLY if partly_lo <= x <= partly_hi else NOT_REPRODUCED

    return Rule(text, fn)


def above(ok, partly=None, fmt="{:g}") -> Rule:
    partly = ok if partly is None else partly
    text = f"> {fmt.format(ok)}" + (f"; partly > {fmt.format(partly)}" if partly != ok else "")
    return Rule(text, lambda x: REPRODUCED if x > ok else PARTLY if x > partly else NOT_REPRODUCED)


def below(ok, partly=None, fmt="{:g}") -> Rule:
    partly = ok if partly is None else partly
    text = f"< {fmt.format(ok)}" + (f"; partly < {fmt.format(partly)}" if partly != ok else "")
    return Rule(text, lambda x: REPRODUCED if x < ok else PARTLY if x < partly else NOT_REPRODUCED)


def outside(lo, hi) -> Rule:
    return Rule(f"outside {lo:g}-{hi:g}", lambda x: NOT_REPRODUCED if lo <= x <= hi else REPRODUCED)


def at_least(ok, partly, what="") -> Rule:
    """x >= ok (a share, shown in %); partly x >= partly."""
    return Rule(
        f"≥ {ok:.0%}{what}; partly ≥ {partly:.0%}",
        lambda x: REPRODUCED
        if x >= ok - 1e-12
        else PARTLY
        if x >= partly - 1e-12
        else NOT_REPRODUCED,
        "share",
    )


def at_most(ok, partly, what="") -> Rule:
    """x <= ok (a share, shown in %); partly x <= partly."""
    return Rule(
        f"≤ {ok:.0%}{what}; partly ≤ {partly:.0%}",
        lambda x: REPRODUCED
        if x <= ok + 1e-12
        else PARTLY
        if x <= partly + 1e-12
        else NOT_REPRODUCED,
        "share",
    )


TREND = at_least(TREND_OK, TREND_PARTLY, " of the neighbouring pairs")
ALL = Rule(
    "at every rate (ties within 5 % count)",
    lambda x: REPRODUCED if x >= 1 - 1e-12 else NOT_REPRODUCED,
    "share",
)


# ---------------------------------------------------------------------------------------
# the claims


@dataclass(frozen=True)
class Claim:
    key: str
    section: str
    statement: str
    measure: Callable[[View], float] | None
    rule: Rule | None
    fails_if: str
    unit: str = ""
    scale: float = 1.0
    reason: str = ""  # why the statement cannot be checked (measure None)
    reading: str = ""  # the sensitivity table's readings: which one

    @property
    def checkable(self) -> bool:
        return self.measure is not None


SLOW, FAST = (0.25, 0.5, 1.0), (2.0, 4.0, 8.0, 16.0, 32.0)


def resolved_mean(col, ks, vs) -> Callable[[View], float]:
    """The mean of an event measure over the cases ks x vs, where they are resolved in time."""

    def m(v):
        _resolved(v, ks, vs)
        return cases_mean(v, col, ks, vs)

    return m


def resolved_trend(col, along, increasing, vs, ks=STIFFNESSES) -> Callable[[View], float]:
    def m(v):
        _resolved(v, ks, vs)
        return trend(v, col, along, increasing, ks, vs)

    return m


def resolved_ratio(col, a, b, den_col=None) -> Callable[[View], float]:
    """col at case a over den_col (default col) at case b, both resolved in time."""

    def m(v):
        _resolved(v, tuple(sorted({a[0], b[0]})), tuple(sorted({a[1], b[1]})))
        return ratio(v, (a[0], a[1], col), (b[0], b[1], den_col or col))

    return m


def _resolved(v: View, ks, vs) -> None:
    """NotTestable unless the events of every case were sampled finely enough (P / 4)."""
    t = v.table("events_resolved", ks, vs).to_numpy(dtype=float)
    if not np.all(t >= 1 - 1e-12):
        bad = [
            f"({k / 1000:g} kN/m, {vv:g} m/s)"
            for (i, k) in enumerate(ks)
            for (j, vv) in enumerate(vs)
            if not t[i, j] >= 1 - 1e-12
        ]
        raise NotTestable(
            "the events are not resolved in time (sampled coarser than a quarter of the "
            f"spring period) at {', '.join(bad[:4])}{' ...' if len(bad) > 4 else ''}"
        )


def _case_r(v: View, col, k, v_, resolved=True) -> float:
    if resolved:
        _resolved(v, (k,), (v_,))
    return _finite(v.get(k, v_, col), f"{col} at ({k / 1000:g} kN/m, {v_:g} m/s)")


def _k_beyond_100(v: View) -> float:
    """Mean over the rates the study has at k = 1000 kN/m of |Fr / Fr(100 kN/m) - 1|."""
    vs = [vv for vv in RATES if v.has(1e6, vv)]
    if not vs:
        raise NotTestable("the study has no case with k > 100 kN/m (Table 2 has none)")
    return float(
        np.mean(
            [abs(v.get(1e6, vv, "mean_froude") / v.get(K100, vv, "mean_froude") - 1) for vv in vs]
        )
    )


def _short_outnumber_long(v: View) -> float:
    short = v.table("short_chains_window_mean").to_numpy(dtype=float)
    long_ = v.table("mean_long_chains").to_numpy(dtype=float)
    return float(np.mean(short > long_))


def _short_peakiness(v: View) -> float:
    """The short chains' peak-to-mean ratio over the window at 100 kN/m over that at 1 kN/m
    (0.25 m/s)."""
    stiff = ratio(
        v, (K100, 0.25, "short_chains_window_max"), (K100, 0.25, "short_chains_window_mean")
    )
    soft = ratio(v, (K1, 0.25, "short_chains_window_max"), (K1, 0.25, "short_chains_window_mean"))
    return stiff / soft


def _phi_slow_off(v: View) -> float:
    t = v.table("mean_solid_fraction", vs=(0.25, 0.5, 1.0, 2.0)).to_numpy(dtype=float)
    return float(np.nanmax(np.abs(t - 0.6)))


def _spearman(x, y) -> float:
    from scipy.stats import spearmanr

    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 4:
        raise NotTestable("fewer than 4 cases")
    return float(spearmanr(x[ok], y[ok]).statistic)


def _phi_vs_fr(v: View) -> float:
    fr = v.table("mean_froude").to_numpy(dtype=float).ravel()
    phi = v.table("mean_solid_fraction").to_numpy(dtype=float).ravel()
    return _spearman(fr, phi)


def _phi_beyond_fr5(v: View) -> float:
    """Two conditions, 1 point each: the cases with Fr > 5 have a lower mean solid fraction
    than those at v <= 2 m/s by more than the combined sd; and among them phi falls as Fr
    rises (Spearman < 0). Value: the points (0, 1 or 2)."""
    fr = v.table("mean_froude")
    phi = v.table("mean_solid_fraction")
    hi = (fr > 5).to_numpy()
    if hi.sum() < 2:
        raise NotTestable("fewer than two cases with Fr > 5")
    slow = phi[[c for c in phi.columns if c <= 2]].to_numpy(dtype=float).ravel()
    fast = phi.to_numpy(dtype=float)[hi]
    sd = np.sqrt(
        np.nanmean([v.sd(k, vv, "mean_solid_fraction") ** 2 for k in STIFFNESSES for vv in RATES])
    )
    lower = np.nanmean(slow) - np.nanmean(fast) > (np.sqrt(2) * sd if np.isfinite(sd) else 0.0)
    falls = _spearman(fr.to_numpy(dtype=float)[hi], fast) < 0 if hi.sum() >= 4 else False
    return float(lower) + float(falls)


def _eta_share_of_rate(v: View) -> float:
    """The drag rate's share of the spread of phi over the cases that the rate and the stiffness
    explain: eta2_v / (eta2_v + eta2_k), eta2 the between-group sum of squares over the total.
    A share, not the ratio eta2_v / eta2_k: the same thresholds (a ratio of 2 is a share of
    2/3, a ratio of 1 a share of 1/2), but bounded, so that one packing where k explains almost
    nothing cannot carry the mean and the spread over packings."""
    phi = v.table("mean_solid_fraction").to_numpy(dtype=float)
    m = np.nanmean(phi)
    ss = np.nansum((phi - m) ** 2)
    if ss == 0:
        raise NotTestable("the solid fraction is the same in every case")
    eta_v = np.nansum(phi.shape[0] * (np.nanmean(phi, axis=0) - m) ** 2) / ss
    eta_k = np.nansum(phi.shape[1] * (np.nanmean(phi, axis=1) - m) ** 2) / ss
    if eta_v + eta_k == 0:
        raise NotTestable("neither the drag rate nor the stiffness moves the solid fraction")
    return float(eta_v / (eta_v + eta_k))


def _range_over_rates_rises_with_k(v: View) -> float:
    t = v.table("max_intruder_force_N").to_numpy(dtype=float)
    r = t.max(axis=1) - t.min(axis=1)
    return float(np.mean(np.diff(r) > 0))


def _linear_in_rate(v: View) -> float:
    """Mean over the stiffnesses of the R^2 of a straight line through max |F_intr| against v."""
    t = v.table("max_intruder_force_N")
    vs = np.array(t.columns, dtype=float)
    r2 = []
    for _, row in t.iterrows():
        y = row.to_numpy(dtype=float)
        a, b = np.polyfit(vs, y, 1)
        ss = ((y - y.mean()) ** 2).sum()
        r2.append(1 - ((y - (a * vs + b)) ** 2).sum() / ss if ss > 0 else NAN)
    return float(np.nanmean(r2))


def _softer_lower_extremes(v: View) -> float:
    """Share of the 6 neighbouring pairs (in k) in which the softer spring has both the lower
    largest and the lower smallest peak tension over the rates (3 pairs each)."""
    t = v.table("max_tension_N").to_numpy(dtype=float)
    hi, lo = t.max(axis=1), t.min(axis=1)
    return float(np.mean(np.r_[np.diff(hi) > 0, np.diff(lo) > 0]))


def _stiff_drop(v: View) -> float:
    """From (0.25 m/s) to (32 m/s) at 100 kN/m: 2 points when the normalised work is
    ≈ 100 % (≥ 0.9) at 0.25 m/s and just above 60 % (0.6-0.7) at 32 m/s, 1 when it at least
    falls by 0.15, 0 otherwise."""
    a, b = v.get(K100, 0.25, "w_bulk_fraction"), v.get(K100, 32, "w_bulk_fraction")
    if a >= 0.9 and 0.6 <= b <= 0.7:
        return 2.0
    return 1.0 if a - b >= 0.15 else 0.0


def _efficiency_ranges(v: View) -> float:
    """Range over the rates of the normalised work: 2 when ≈ 40 % (30-50) for 100 kN/m and
    ≈ 20 % (10-30) for 0.1 kN/m; 1 when each is within 20 points and the stiff one is larger;
    else 0."""
    t = v.table("w_bulk_fraction").to_numpy(dtype=float)
    r = t.max(axis=1) - t.min(axis=1)
    stiff, soft = r[-1], r[0]
    if abs(stiff - 0.4) <= 0.1 and abs(soft - 0.2) <= 0.1:
        return 2.0
    return 1.0 if abs(stiff - 0.4) <= 0.2 and abs(soft - 0.2) <= 0.2 and stiff > soft else 0.0


def _uniform_efficiency(v: View) -> float:
    t = v.table("w_bulk_fraction").to_numpy(dtype=float)
    return float(np.nanstd(t) / np.nanmean(t))


def _reduction_at_32(v: View) -> float:
    """The largest reduction factor 1 - W_bulk / W_spring over the stiffnesses at 32 m/s."""
    return float(max(1 - v.get(k, 32, "w_bulk_fraction") for k in STIFFNESSES))


def _points(ok=2, partly=1) -> Rule:
    return Rule(
        f"{ok} of {ok} conditions; partly {partly}",
        lambda x: REPRODUCED if x >= ok else PARTLY if x >= partly else NOT_REPRODUCED,
        "points",
    )


CLAIMS: list[Claim] = [
    # ---- 2.2 set-up -------------------------------------------------------------------------
    Claim(
        "setup-stress-parametric",
        "2.2.2",
        "the confining stress on the intruder is 8 kPa in the parametric study",
        lambda v: v.value("packings", "vertical_stress_at_intruder_Pa") / 1000.0,
        band(7.2, 8.8, 6.4, 9.6),
        "the vertical stress at the intruder outside 7.2-8.8 kPa",
        unit="kPa",
    ),
    Claim(
        "setup-stress-calibration",
        "2.1, 2.2.2",
        "the confining stress on the intruder is 2.1 kPa in the calibration box",
        lambda v: v.value("calibration_packings", "vertical_stress_at_intruder_Pa") / 1000.0,
        band(1.89, 2.31, 1.68, 2.52),
        "the vertical stress at the intruder outside 1.89-2.31 kPa",
        unit="kPa",
    ),
    Claim(
        "setup-grains",
        "2.2.2",
        "~7500 grains per simulation in the parametric study",
        lambda v: v.value("packings", "grains"),
        band(6000, 9000, 5000, 10500, "{:.0f}"),
        "the grain count outside 6000-9000 (20 %)",
    ),
    Claim(
        "setup-initial-phi",
        "4.2",
        "the initial solid volume fraction is 0.65",
        lambda v: v.value("packings", "solid_fraction_window"),
        band(0.63, 0.67, 0.61, 0.69),
        "the settled solid fraction in the measuring window outside 0.63-0.67",
    ),
    # ---- 2.2.3: calibration ------------------------------------------------------------------
    Claim(
        "calibration-peaks",
        "2.2.3, Fig. 3",
        "the calibration drag shows several relatively large force peaks, where the intruder becomes stuck",
        lambda v: v.value("calibration", "large_peak_count"),
        above(2.5, 0.5, "{:.1f}"),
        "fewer than 3 tension peaks rising half the mean tension above their surroundings (1-2: partly)",
    ),
    Claim(
        "calibration-decay",
        "2.2.3, Fig. 3",
        "the peaks decrease as the intruder moves across the box (segregation at low confinement)",
        lambda v: _finite(v.value("calibration", "large_peak_decay"), "the peak decay"),
        below(0.8, 1.0),
        "the large peaks of the second half of the drag as high as those of the first (ratio ≥ 1)",
    ),
    Claim(
        "calibration-vs-experiment",
        "2.2.3",
        "the DEM's force peaks are slightly smaller than the experiment's",
        None,
        None,
        "",
        reason="the physical test's recording is not published: only its figure",
    ),
    Claim(
        "no-segregation-8kPa",
        "2.2.3",
        "no segregation effect at the parametric study's 8 kPa: the peaks do not decay along the domain",
        lambda v: _finite(
            _case_r(v, "large_peak_decay", K1, 0.25, resolved=False),
            "the peak decay at (1 kN/m, 0.25 m/s)",
        ),
        band(0.8, 1.25, 0.7, 1.4),
        "the large peaks at (0.25 m/s, 1 kN/m) falling below 0.8 (or rising above 1.25) of their first-half height",
    ),
    # ---- 4.1: time histories ------------------------------------------------------------------
    Claim(
        "rise-linear-soft",
        "4.1, Fig. 6a(i)",
        "at (0.25 m/s, 1 kN/m) the tension initially increases linearly as the assembly is loaded",
        lambda v: _case_r(v, "rise_r2", K1, 0.25),
        above(0.98, 0.9),
        "R² of a straight line through T(t) up to the first slip ≤ 0.98 (≤ 0.9: not)",
    ),
    Claim(
        "first-slip-soft",
        "4.1, Fig. 6a(i)",
        "at (0.25 m/s, 1 kN/m) the intruder slips once the tension overcomes the resistance, reducing the tension",
        lambda v: _case_r(v, "first_drop_fraction", K1, 0.25),
        above(0.1, 0.02),
        "T falls by less than 10 % of the critical tension after the first slip (2 %: not)",
    ),
    Claim(
        "mean-tension-soft",
        "4.1",
        "at (0.25 m/s, 1 kN/m) the mean tension is ≈ 0.4 kN",
        lambda v: v.get(K1, 0.25, "mean_tension_N") / 1000.0,
        band(0.3, 0.5, 0.2, 0.6),
        "the mean tension over the window outside 0.3-0.5 kN",
        unit="kN",
    ),
    Claim(
        "stick-slip-soft",
        "4.1, Fig. 6a(i)",
        "at (0.25 m/s, 1 kN/m) the intruder undergoes relatively long cycles of stick and slip",
        lambda v: _case_r(v, "stick_slip", K1, 0.25),
        at_least(0.9, 0.5, " of the packings"),
        "stick-slip in fewer than 90 % of the packings (50 %: not)",
    ),
    Claim(
        "rise-linear-stiff",
        "4.1, Fig. 6a(ii)",
        "at (0.25 m/s, 100 kN/m) the initial increase of the tension is linear",
        lambda v: _case_r(v, "rise_r2", K100, 0.25),
        above(0.98, 0.9),
        "R² of a straight line through T(t) up to the first slip ≤ 0.98",
    ),
    Claim(
        "critical-sooner-stiff",
        "4.1, Fig. 6a(ii)",
        "with the stiff spring the critical tension for movement is reached sooner",
        resolved_ratio("critical_time_s", (K100, 0.25), (K1, 0.25)),
        below(0.5, 1.0),
        "the time of the first slip at 100 kN/m not less than half that at 1 kN/m (0.25 m/s; ≥ 1: not)",
    ),
    Claim(
        "mean-tension-similar",
        "4.1, Fig. 6a(ii)",
        "the tension cycles at 100 kN/m have a mean similar to 1 kN/m (0.25 m/s)",
        lambda v: ratio(v, (K100, 0.25, "mean_tension_N"), (K1, 0.25, "mean_tension_N")),
        band(0.75, 1.33, 0.5, 2.0),
        "the ratio of the mean tensions outside 0.75-1.33",
    ),
    Claim(
        "cycles-faster-stiff",
        "4.1, Fig. 6a(ii)",
        "the tension cycles at 100 kN/m have a higher frequency than at 1 kN/m (0.25 m/s)",
        resolved_ratio("peak_rate_per_s", (K100, 0.25), (K1, 0.25)),
        above(2.0, 1.0),
        "tension peaks (prominence ≥ 10 % of the mean T) per second at 100 kN/m not above twice those at 1 kN/m",
    ),
    Claim(
        "stick-less-apparent-stiff",
        "4.1, Fig. 6a(ii)",
        "at (0.25 m/s, 100 kN/m) the stick-slip is less apparent: the intruder moves close to the tether",
        resolved_ratio("stick_fraction", (K100, 0.25), (K1, 0.25)),
        below(0.5, 1.0),
        "the intruder sticks at least half as long (share of the window's time) at 100 as at 1 kN/m",
    ),
    Claim(
        "traverse-half",
        "4.1, Fig. 6a(ii)",
        "at 0.25 m/s the traverse takes about half as long at 100 kN/m as at 1 kN/m",
        lambda v: ratio(v, (K100, 0.25, "traverse_time_s"), (K1, 0.25, "traverse_time_s")),
        band(0.4, 0.6, 0.3, 0.75),
        "the ratio of the traverse times outside 0.4-0.6",
    ),
    Claim(
        "strain-hardening-32",
        "4.1, Fig. 6a(iii)",
        "at (32 m/s, 1 kN/m) the tension increases rapidly and nonlinearly, like a strain-hardening material",
        lambda v: _case_r(v, "rise_curvature", K1, 32.0),
        below(0.8, 1.0),
        "the load-up does not soften (slope of its second half over its first ≥ 0.8; ≥ 1: not): "
        "a strain-hardening curve rises at a falling rate",
    ),
    Claim(
        "no-stick-slip-32",
        "4.1, Fig. 6a(iii)",
        "at 32 m/s the intruder does not clearly exhibit stick-slip, for every stiffness",
        resolved_mean("stick_slip", STIFFNESSES, (32.0,)),
        at_most(0.1, 0.3, " of the drags"),
        "stick-slip in more than 10 % of the 32 m/s drags (30 %: not)",
        unit="% of drags",
        scale=100,
    ),
    Claim(
        "qualitatively-unique",
        "4.1",
        "these results are fundamentally different from small-scale tests with smaller grains and impervious barriers",
        None,
        None,
        "",
        reason="a comparison with other studies' set-ups, not a quantity of this one",
    ),
    Claim(
        "fsf-follows-tension",
        "4.1, Fig. 6b",
        "regardless of the stiffness and drag rate, increasing the tension increases "
        "the force in the strong force-chain network",
        lambda v: cases_mean(v, "corr_tension_fsf"),
        above(0.5, 0.2),
        "the mean over the cases of the correlation (Pearson r) of T and |F_SF| over the window ≤ 0.5 (≤ 0.2: not)",
    ),
    Claim(
        "fintr-small-soft",
        "4.1, Fig. 6b(i)",
        "at (0.25 m/s, 1 kN/m) the force on the intruder is only a small proportion of the tension",
        lambda v: v.get(K1, 0.25, "share_eq4"),
        below(0.3, 0.6),
        "<|F_intr,x|> / <T> over the window ≥ 0.3 (Eq. 4)",
    ),
    Claim(
        "fintr-negligible-stiff",
        "4.1, Fig. 6b(ii)",
        "at (0.25 m/s, 100 kN/m) the force on the intruder is negligible",
        lambda v: v.get(K100, 0.25, "share_eq4"),
        below(0.1, 0.3),
        "<|F_intr,x|> / <T> ≥ 0.1 (Eq. 4)",
    ),
    Claim(
        "fintr-higher-fast",
        "4.1, Fig. 6b(iii)",
        "at 32 m/s the force on the intruder is proportionately higher than at low rates, owing to dynamic loading",
        lambda v: ratio(v, (K1, 32.0, "share_eq4"), (K1, 0.25, "share_eq4")),
        above(1.5, 1.0),
        "the share <|F_intr,x|> / <T> at (32 m/s, 1 kN/m) not above 1.5 times that at 0.25 m/s",
    ),
    Claim(
        "fintr-collisional",
        "4.1, 5",
        "the force on the intruder is primarily due to contacts and collisions with the "
        "grains rather than a reaction to the tension",
        lambda v: cases_mean(v, "dynamic_share"),
        above(0.5, 0.2),
        "the part of F_intr not balancing T, <|F_intr,x + T|> / <|F_intr,x|>, at most half on average over the cases",
    ),
    Claim(
        "bulk-force-rapid-32",
        "4.1, Fig. 6b(iii)",
        "at 32 m/s the force in the bulk changes rapidly as grains rearrange",
        None,
        None,
        "",
        reason="no quantity is given: 'rapidly' has no scale to test against",
    ),
    Claim(
        "short-outnumber-long",
        "4.1, Fig. 6c",
        "the dense bed favours shorter chains: short chains (3-5 contacts) outnumber long ones (≥ 6)",
        _short_outnumber_long,
        at_least(0.9, 0.5, " of the cases"),
        "short chains fewer than long ones in more than 10 % of the cases (half: not)",
        unit="% of cases",
        scale=100,
    ),
    Claim(
        "short-spike-slips",
        "4.1, Fig. 6c(i)",
        "at (0.25 m/s, 1 kN/m) the number of short chains spikes during the slips",
        resolved_ratio("short_chains_slip", (K1, 0.25), (K1, 0.25), "short_chains_stick"),
        above(1.2, 1.0),
        "the mean short-chain count in slips not above 1.2 times that in sticks",
    ),
    Claim(
        "long-steady-slips",
        "4.1, Fig. 6c(i)",
        "the number of long chains does not vary significantly with the stick-slip",
        resolved_ratio("long_chains_slip", (K1, 0.25), (K1, 0.25), "long_chains_stick"),
        band(0.8, 1.25, 0.67, 1.5),
        "the long-chain count in slips outside 0.8-1.25 of that in sticks",
    ),
    Claim(
        "no-short-peaks-stiff",
        "4.1, Fig. 6c(ii)",
        "at (0.25 m/s, 100 kN/m) the large peaks in the number of short chains are absent",
        _short_peakiness,
        below(0.8, 1.0),
        "the short chains' peak-to-mean ratio at 100 kN/m at least 0.8 of that at 1 kN/m",
    ),
    Claim(
        "fewer-long-stiff",
        "4.1, Fig. 6c(ii)",
        "at (0.25 m/s, 100 kN/m) the population of long chains is slightly smaller than at 1 kN/m",
        lambda v: ratio(v, (K100, 0.25, "mean_long_chains"), (K1, 0.25, "mean_long_chains")),
        band(0.7, 0.99, 0.5, 1.0),
        "the ratio of the mean long-chain counts ≥ 1 (or below 0.5: not slight)",
    ),
    Claim(
        "short-spike-32",
        "4.1, Fig. 6c(iii)",
        "at (32 m/s, 1 kN/m) there is a large initial spike in the number of short chains",
        lambda v: ratio(
            v, (K1, 32.0, "short_chains_early_peak"), (K1, 32.0, "short_chains_initial")
        ),
        above(1.5, 1.2),
        "the early peak of the short-chain count not above 1.5 times its initial value",
    ),
    Claim(
        "short-no-return-32",
        "4.1, Fig. 6c(iii)",
        "at (32 m/s, 1 kN/m) the number of short chains does not return to its initial value once the intruder moves",
        lambda v: ratio(
            v, (K1, 32.0, "short_chains_window_mean"), (K1, 32.0, "short_chains_initial")
        ),
        outside(0.8, 1.25),
        "the window's mean short-chain count within 0.8-1.25 of the initial one",
    ),
    # ---- Fig. 5 -------------------------------------------------------------------------------
    Claim(
        "fig5-chains-rest",
        "3, Fig. 5(i)",
        "at rest the strong force chains lie both in front of and behind the intruder",
        lambda v: v.value("figure5", "front_share_rest"),
        band(0.3, 0.7, 0.2, 0.8),
        "more than 70 % (or fewer than 30 %) of the strong chains in front of the intruder at t = 0",
    ),
    Claim(
        "fig5-chains-moving",
        "3, Fig. 5(ii, iii)",
        "once the intruder moves the strong force chains lie mostly in front of it",
        lambda v: v.value("figure5", "front_share_moving"),
        above(0.6, 0.5),
        "60 % or fewer of the strong chains in front of the moving intruder (half or fewer: not)",
    ),
    Claim(
        "fig5-timing",
        "3, Fig. 5",
        "at (8 m/s, 1 kN/m) the intruder is still crossing the domain at t = 0.22 and 0.26 s",
        lambda v: _finite(
            v.get(K1, 8.0, "traverse_time_s"), "the traverse time at (8 m/s, 1 kN/m)"
        ),
        above(0.26, 0.13, "{:.2f}"),
        "the intruder reaches 18 δ before 0.26 s (before 0.13 s: not)",
        unit="s",
    ),
    Claim(
        "fig5-force-scale",
        "3, Fig. 5",
        "the strong chains carry contact forces up to about 1 kN (Fig. 5's colour scale)",
        lambda v: v.value("figure5", "max_chain_force_N") / 1000.0,
        band(0.5, 2.0, 0.25, 4.0),
        "the largest chain contact force of the drag outside 0.5-2 kN",
        unit="kN",
    ),
    # ---- 4.1 summary and 5 ----------------------------------------------------------------------
    Claim(
        "longer-sticks-softer",
        "abstract, 4.1, 5",
        "softer springs cause (significantly) longer sticks between slips",
        resolved_trend("mean_stick_duration_s", "K", False, SLOW),
        TREND,
        "the mean stick duration not falling with k in ≥ 90 % of the neighbouring pairs at ≤ 1 m/s",
    ),
    Claim(
        "longer-traverse-softer",
        "4.1, 5",
        "softer springs prolong the time the intruder needs to traverse the domain",
        lambda v: trend(v, "traverse_time_s", "K", False),
        TREND,
        "the traverse time not falling with k in ≥ 90 % of the neighbouring pairs",
    ),
    Claim(
        "stick-slip-prominent-soft",
        "4.2, Fig. 6a",
        "lower stiffnesses show a more prominent stick-slip",
        resolved_trend("stick_fraction", "K", False, SLOW),
        TREND,
        "the share of the time the intruder sticks not falling with k in ≥ 90 % of the pairs at ≤ 1 m/s",
    ),
    Claim(
        "rapid-stick-slip-stiff",
        "4.1, Fig. 6b(ii)",
        "at (0.25 m/s, 100 kN/m) the intruder undergoes rapid stick-slip",
        lambda v: _case_r(v, "stick_slip", K100, 0.25),
        at_least(0.9, 0.5, " of the packings"),
        "stick-slip (resolved in time) in fewer than 90 % of the packings",
    ),
    Claim(
        "no-stick-slip-stiff-fast",
        "abstract, 4.1, 5",
        "stick-slip is not observed for stiff springs (≥ 10 kN/m) at drag rates above 1 m/s, where the bed fluidises",
        resolved_mean("stick_slip", (K10, K100), FAST),
        at_most(0.1, 0.3, " of the drags"),
        "stick-slip (resolved in time) in more than 10 % of those drags",
    ),
    Claim(
        "soft-slow-stick-slip",
        "4.1, 5",
        "soft springs (≤ 1 kN/m) at ≤ 1 m/s show stick-slip",
        resolved_mean("stick_slip", (K01, K1), SLOW),
        at_least(0.9, 0.5, " of the drags"),
        "stick-slip in fewer than 90 % of those drags",
    ),
    # ---- 4.2: Froude number and solid fraction ------------------------------------------------
    Claim(
        "fr-rises-rate",
        "4.2, Fig. 7a",
        "Fr increases with the drag rate for every stiffness",
        lambda v: trend(v, "mean_froude", "V", True),
        TREND,
        "Fr not rising with v in ≥ 90 % of the pairs",
    ),
    Claim(
        "fr-max-stiffest",
        "4.2, Fig. 7a",
        "Fr is largest for k = 100 kN/m",
        lambda v: extreme_share(v, "mean_froude", K100, RATES, largest=True),
        band(0.9, 1.0, 0.6, 1.0),
        "k = 100 kN/m not the largest Fr (within 5 %) at ≥ 90 % of the rates",
    ),
    Claim(
        "fr-k-weak-slow-strong-fast",
        "4.2, Fig. 7a",
        "Fr depends weakly on k at ≤ 1 m/s and strongly above 1 m/s",
        lambda v: k_spread(v, "mean_froude", FAST) / k_spread(v, "mean_froude", SLOW),
        above(2.0, 1.0),
        "the relative spread of Fr across k above 1 m/s not above twice that at ≤ 1 m/s",
    ),
    Claim(
        "speed-matches-slow",
        "4.2",
        "at low drag rates (≤ 1 m/s) the intruder matches the imposed rate",
        lambda v: cases_mean(v, "mean_intruder_speed_m_s", vs=(0.25, 0.5, 1.0), scale="V"),
        band(0.9, 1.1, 0.75, 1.25),
        "the mean intruder speed over the window outside 0.9-1.1 of v",
    ),
    Claim(
        "speed-lags-fast-soft",
        "4.2",
        "at high drag rates intruders on soft springs cannot reach the tether's rate within the domain",
        lambda v: cases_mean(v, "mean_intruder_speed_m_s", (K01, K1), (8.0, 16.0, 32.0), scale="V"),
        below(0.8, 0.95),
        "the mean intruder speed at ≥ 8 m/s, k ≤ 1 kN/m at least 0.8 of v",
    ),
    Claim(
        "phi-0.6-slow",
        "4.2, Fig. 7b",
        "for v ≤ 2 m/s the mean solid fraction is ≈ 0.6 for each stiffness",
        _phi_slow_off,
        below(0.03, 0.06),
        "any case at ≤ 2 m/s with a mean solid fraction more than 0.03 from 0.6",
    ),
    Claim(
        "phi-falls-fr",
        "4.2, Fig. 7b",
        "as the grain Froude number increases, the mean solid fraction tends to decrease",
        _phi_vs_fr,
        below(-0.5, 0.0),
        "the rank correlation (Spearman) of the cases' φ with their Fr ≥ -0.5",
    ),
    Claim(
        "phi-lower-fr5",
        "4.2, Fig. 7b",
        "as Fr increases beyond 5, the solid fraction decreases",
        _phi_beyond_fr5,
        _points(),
        "φ of the Fr > 5 cases not lower than at ≤ 2 m/s by more than the spread, and not falling with Fr among them",
    ),
    Claim(
        "phi-rate-not-k",
        "4.2",
        "the solid fraction's evolution is governed by Fr, which depends primarily on "
        "the drag rate rather than the stiffness",
        _eta_share_of_rate,
        above(2 / 3, 0.5, "{:.3g}"),
        "the drag rate's share η²_v / (η²_v + η²_k) of φ's variance over the cases at most 2/3 "
        "(the rate explaining no more than twice what k explains)",
    ),
    Claim(
        "phi-three-regimes",
        "4.2",
        "there are three regimes of the solid fraction's evolution",
        None,
        None,
        "",
        reason="the regimes are named by their causes, with no bounds in Fr or v to test against",
    ),
    Claim(
        "k-beyond-100",
        "2.3, Fig. 7a",
        "increasing the stiffness beyond 100 kN/m has a negligible effect on the flow dynamics (Fr)",
        _k_beyond_100,
        below(0.05, 0.15),
        "Fr at 1000 kN/m more than 5 % from Fr at 100 kN/m on average",
    ),
    # ---- 4.3: maxima ----------------------------------------------------------------------------
    Claim(
        "tmax-rises-rate",
        "4.3, Fig. 8a",
        "increasing the drag rate increases the maximum tension",
        lambda v: trend(v, "max_tension_N", "V", True),
        TREND,
        "max T not rising with v in ≥ 90 % of the pairs",
    ),
    Claim(
        "tmax-rises-k",
        "4.3, Fig. 8a",
        "increasing the stiffness increases the maximum tension",
        lambda v: trend(v, "max_tension_N", "K", True),
        TREND,
        "max T not rising with k in ≥ 90 % of the pairs",
    ),
    Claim(
        "fmax-rises-rate",
        "4.3, Fig. 8b",
        "increasing the drag rate increases the peak force on the intruder",
        lambda v: trend(v, "max_intruder_force_N", "V", True),
        TREND,
        "max |F_intr,x| not rising with v in ≥ 90 % of the pairs",
    ),
    Claim(
        "fmax-range-rises-k",
        "4.3, Fig. 8b",
        "as k increases from 0.1 to 100 kN/m the range of forces on the intruder (over the rates) increases",
        _range_over_rates_rises_with_k,
        band(0.99, 1.0, 0.6, 1.0),
        "the range over the rates of max |F_intr,x| not growing at each step in k",
    ),
    Claim(
        "fmax-soft-largest-slow",
        "4.3, Fig. 8b",
        "at 0.25 m/s the force on the intruder is strongest for k = 0.1 kN/m",
        lambda v: extreme_share(v, "max_intruder_force_N", K01, (0.25,), largest=True),
        ALL,
        "another stiffness more than 5 % above k = 0.1 kN/m's max |F_intr,x| at 0.25 m/s",
    ),
    Claim(
        "fmax-soft-smallest-fast",
        "4.3, Fig. 8b",
        "at 32 m/s the force on the intruder is weakest for k = 0.1 kN/m",
        lambda v: extreme_share(v, "max_intruder_force_N", K01, (32.0,), largest=False),
        ALL,
        "another stiffness more than 5 % below k = 0.1 kN/m's max |F_intr,x| at 32 m/s",
    ),
    Claim(
        "fmax-linear",
        "4.3, Fig. 8b",
        "the increase in the force (with the drag rate) is linear",
        _linear_in_rate,
        above(0.95, 0.8),
        "the mean over k of R² of a straight line through max |F_intr,x| against v ≤ 0.95",
    ),
    Claim(
        "fmax-order-stiff",
        "4.3, Fig. 8b",
        "for stiffer springs (100 kN/m) the forces on the intruder are almost an order of "
        "magnitude stronger (than 0.1 kN/m, at 32 m/s)",
        lambda v: ratio(
            v, (K100, 32.0, "max_intruder_force_N"), (K01, 32.0, "max_intruder_force_N")
        ),
        band(5, 20, 3, 30),
        "the ratio of the max |F_intr,x| at 32 m/s outside 5-20",
    ),
    Claim(
        "slip-uniform-soft",
        "4.3",
        "with a low k the tension falls slowly during a slip (ΔT = k Δx), so the force on the intruder stays uniform",
        None,
        None,
        "",
        reason="ΔT = k Δx is Eq. 3 itself: true by construction for any drag, so no test can fail",
    ),
    Claim(
        "fmax-rises-k-fast",
        "4.3",
        "at higher drag rates the peak impact force is higher for stiffer obstacles (soft ones lag behind the tether)",
        lambda v: trend(v, "max_intruder_force_N", "K", True, vs=(8.0, 16.0, 32.0)),
        TREND,
        "max |F_intr,x| not rising with k in ≥ 90 % of the pairs at ≥ 8 m/s",
    ),
    Claim(
        "softer-lower-extremes",
        "5",
        "the peak loads of a softer obstacle have lower maximum and minimum values (over the drag rates)",
        _softer_lower_extremes,
        TREND,
        "the largest or the smallest max T over the rates not rising with k in ≥ 90 % of the 6 pairs",
    ),
    # ---- 4.4: work ------------------------------------------------------------------------------
    Claim(
        "wbulk-flat-slow",
        "4.4, Fig. 9a",
        "the work done on the assembly is approximately constant across stiffnesses at ≤ 1 m/s",
        lambda v: k_spread(v, "w_bulk_J", SLOW),
        below(0.3, 0.5),
        "the relative spread of W_bulk across k at ≤ 1 m/s ≥ 0.3",
    ),
    Claim(
        "wbulk-rises-fast",
        "4.4, Fig. 9a",
        "for v ≥ 2 m/s the work done on the assembly increases with the rate",
        lambda v: trend(v, "w_bulk_J", "V", True, vs=FAST),
        TREND,
        "W_bulk not rising with v at ≥ 2 m/s in ≥ 90 % of the pairs",
    ),
    Claim(
        "wbulk-diverges-fast",
        "4.4, Fig. 9a",
        "for v ≥ 2 m/s the work on the assembly diverges across the stiffnesses",
        lambda v: k_spread(v, "w_bulk_J", FAST) / k_spread(v, "w_bulk_J", SLOW),
        above(2.0, 1.0),
        "the relative spread of W_bulk across k at ≥ 2 m/s not above twice that at ≤ 1 m/s",
    ),
    Claim(
        "stiff-dissipates-more",
        "abstract, 4.4, 5",
        "more flexible obstacles cause less energy to be dissipated in the assembly than stiffer ones (v ≥ 2 m/s)",
        lambda v: trend(v, "w_bulk_J", "K", True, vs=FAST),
        TREND,
        "W_bulk not rising with k at ≥ 2 m/s in ≥ 90 % of the pairs",
    ),
    Claim(
        "efficiency-80",
        "4.4, Fig. 9b",
        "the normalised work averages ≈ 80 % over the stiffnesses and drag rates",
        lambda v: cases_mean(v, "w_bulk_fraction"),
        band(0.7, 0.9, 0.6, 0.95, "{:.0%}"),
        "the mean over the cases of W_bulk / W_spring outside 70-90 %",
        unit="%",
        scale=100,
    ),
    Claim(
        "efficiency-60-everywhere",
        "abstract, 4.4, 5",
        "at least 60 % of the work is transferred to the assembly regardless of the drag rate and stiffness",
        lambda v: float(np.nanmin(v.table("w_bulk_fraction").to_numpy(dtype=float))),
        band(0.6, 1.0, 0.5, 1.0, "{:.0%}"),
        "a case with W_bulk / W_spring below 60 % (50 %: not)",
        unit="%",
        scale=100,
    ),
    Claim(
        "efficiency-uniform",
        "4.4, Fig. 9b",
        "the normalised work is relatively uniform across the stiffnesses and drag rates",
        _uniform_efficiency,
        below(0.15, 0.3),
        "the coefficient of variation of W_bulk / W_spring over the cases ≥ 0.15",
    ),
    Claim(
        "efficiency-falls-rate",
        "4.4, Fig. 9b",
        "the energy-dissipation efficiency of the assembly falls with (is inversely related to) the drag rate",
        lambda v: trend(v, "w_bulk_fraction", "V", False),
        TREND,
        "W_bulk / W_spring not falling with v in ≥ 90 % of the pairs",
    ),
    Claim(
        "efficiency-stiff-100-to-60",
        "4.4, Fig. 9b",
        "for k = 100 kN/m the normalised work is almost 100 % at 0.25 m/s and slightly above 60 % at 32 m/s",
        _stiff_drop,
        _points(),
        "not ≥ 90 % at 0.25 m/s with 60-70 % at 32 m/s (partly: a fall of at least 15 points)",
    ),
    Claim(
        "efficiency-ranges",
        "4.4, Fig. 9b",
        "the range of the normalised work over the rates is ≈ 40 % for the stiffest and ≈ 20 % for the softest spring",
        _efficiency_ranges,
        _points(),
        "the ranges not within 10 points of 40 % and 20 % (partly: within 20 points, stiff above soft)",
    ),
    Claim(
        "reduction-factor-0.4",
        "4.4",
        "the equivalent reduction factors range from almost zero (slow, stiff) to just under 0.4 at 32 m/s",
        _reduction_at_32,
        band(0.3, 0.4, 0.2, 0.5),
        "the largest 1 - W_bulk / W_spring at 32 m/s outside 0.3-0.4",
    ),
    Claim(
        "literature-range",
        "4.4",
        "the reduction factors fall within the 0.08-0.64 range reported for flexible barriers",
        None,
        None,
        "",
        reason="a comparison with other studies' barriers, covered by the reduction-factor row",
    ),
]


def _reading_claims() -> list[Claim]:
    """The Fig. 6b and Fig. 9b statements under the other readings of F_intr and Eq. 7: the
    sensitivity table (not tallied)."""
    out = []
    share = {"damping": "share_damping", "neighbours": "share_neighbours"}
    work = {
        "literal": "w_bulk_fraction_literal",
        "damping": "w_bulk_fraction_damping",
        "neighbours": "w_bulk_fraction_neighbours",
        "dissipation": "w_bulk_fraction_dissipation",
    }
    for name, col in share.items():
        for base in ("fintr-small-soft", "fintr-negligible-stiff", "fintr-higher-fast"):
            c = next(c for c in CLAIMS if c.key == base)
            out.append(
                Claim(
                    f"{base}[{name}]",
                    c.section,
                    c.statement,
                    (lambda m, col=col: lambda v: m(_Renamed(v, {"share_eq4": col})))(c.measure),
                    c.rule,
                    c.fails_if,
                    reading=name,
                )
            )
    for name, col in work.items():
        for base in (
            "efficiency-80",
            "efficiency-60-everywhere",
            "efficiency-falls-rate",
            "efficiency-stiff-100-to-60",
            "efficiency-ranges",
            "reduction-factor-0.4",
        ):
            c = next(c for c in CLAIMS if c.key == base)
            out.append(
                Claim(
                    f"{base}[{name}]",
                    c.section,
                    c.statement,
                    (lambda m, col=col: lambda v: m(_Renamed(v, {"w_bulk_fraction": col})))(
                        c.measure
                    ),
                    c.rule,
                    c.fails_if,
                    unit=c.unit,
                    scale=c.scale,
                    reading=name,
                )
            )
    return out


class _Renamed:
    """A view in which one measure reads another column (the other readings)."""

    def __init__(self, view: View, names: dict):
        self._v, self._names = view, names
        self.one_packing = view.one_packing

    def __getattr__(self, name):
        return getattr(self._v, name)

    def get(self, k, v, col):
        return self._v.get(k, v, self._names.get(col, col))

    def sd(self, k, v, col):
        return self._v.sd(k, v, self._names.get(col, col))

    def table(self, col, ks=STIFFNESSES, vs=RATES):
        return self._v.table(self._names.get(col, col), ks, vs)


SENSITIVITY: list[Claim] = _reading_claims()


# ---------------------------------------------------------------------------------------
# evaluation


def _measure(claim: Claim, view) -> float:
    with np.errstate(all="ignore"):
        x = claim.measure(view)
    x = float(x)
    if not np.isfinite(x):
        raise NotTestable("the measure is not defined (NaN)")
    return x


def _format(claim: Claim, value: float, sd: float, n: int) -> str:
    kind = claim.rule.kind
    scale, unit = (100.0, "%") if kind == "share" else (claim.scale, claim.unit)
    if kind == "points":
        s = f"{value:.0f} of {claim.rule.text.split(' of ')[1].split()[0]} conditions"
        return s + (f" (± {sd:.2g} over packings, n = {n})" if np.isfinite(sd) else f" (n = {n})")
    s = f"{value * scale:.3g}"
    if np.isfinite(sd):
        s += f" ± {sd * scale:.2g}"
    return f"{s}{' ' + unit if unit else ''} (n = {n})"


def views(evidence: Evidence) -> dict:
    """The views a claim is evaluated on: None the means over packings, then each packing."""
    return {None: evidence.view(), **{p: evidence.view(p) for p in evidence.packing_ids()}}


def evaluate_claim(claim: Claim, evidence: Evidence, views_: dict | None = None) -> dict:
    row = {
        "key": claim.key,
        "section": claim.section,
        "statement": claim.statement,
        "rule": claim.rule.text if claim.rule else "—",
        "fails if": claim.fails_if or "—",
        "reading": claim.reading or "the chosen one",
    }
    if not claim.checkable:
        return {
            **row,
            "ours": claim.reason,
            "value": NAN,
            "sd": NAN,
            "n": 0,
            "verdict": CANNOT,
            "spread": "—",
        }
    vs = views(evidence) if views_ is None else views_
    try:
        value = _measure(claim, vs[None])
    except NotTestable as e:
        return {
            **row,
            "ours": str(e),
            "value": NAN,
            "sd": NAN,
            "n": 0,
            "verdict": NOT_TESTED,
            "spread": "—",
        }
    per = []
    for p, view in vs.items():
        if p is None:
            continue
        try:
            per.append(_measure(claim, view))
        except (NotTestable, ValueError, ZeroDivisionError, KeyError, IndexError):
            pass
    n = len(per)
    sd = float(np.std(per, ddof=1)) if n > 1 else NAN
    verdict = claim.rule(value)
    if n <= 1 or not np.isfinite(sd):
        spread = "n = 1" if n <= 1 else "—"
    else:
        spread = (
            "spread could flip"
            if {claim.rule(value - sd), claim.rule(value + sd)} - {verdict}
            else "robust"
        )
    return {
        **row,
        "ours": _format(claim, value, sd, max(n, 1)),
        "value": value,
        "sd": sd,
        "n": n,
        "verdict": verdict,
        "spread": spread,
    }


def evaluate(evidence: Evidence, claims: list[Claim] | None = None) -> pd.DataFrame:
    """One row per claim: key, section, statement, rule, fails if, ours, value, sd, n,
    verdict, spread."""
    vs = views(evidence)
    return pd.DataFrame(
        [evaluate_claim(c, evidence, vs) for c in (CLAIMS if claims is None else claims)]
    )


#: the columns of a report's claims.csv (one row per statement, in the table's order)
CSV_COLUMNS = ["key", "section", "statement", "rule", "value", "sd", "n", "verdict", "spread"]


def tally(table: pd.DataFrame) -> dict:
    """How many statements have each verdict, and how many verdicts the spread could flip."""
    c = table["verdict"].value_counts()
    out = {v: int(c.get(v, 0)) for v in VERDICTS}
    out["statements"] = len(table)
    out["spread could flip"] = int((table["spread"] == "spread could flip").sum())
    return out


def summary(table: pd.DataFrame) -> str:
    t = tally(table)
    return (
        f"{t['statements']} statements: reproduced {t[REPRODUCED]}, partly {t[PARTLY]}, "
        f"not reproduced {t[NOT_REPRODUCED]}, not tested {t[NOT_TESTED]}, cannot be checked {t[CANNOT]}; "
        f"{t['spread could flip']} verdict(s) the spread over packings could flip"
    )


def to_markdown(table: pd.DataFrame, sensitivity: bool = False) -> str:
    cols = ["section", "statement", "rule", "ours", "verdict", "spread"]
    if sensitivity:
        cols = ["section", "reading", "statement", "rule", "ours", "verdict"]
    return markdown(table[cols])


def rules_markdown(claims: list[Claim] | None = None) -> str:
    """The rule list (docs/claims.md): key, section, statement, rule, what would make it fail."""
    rows = [
        {
            "key": c.key,
            "section": c.section,
            "statement": c.statement,
            "rule": c.rule.text if c.rule else "—",
            "fails if": c.fails_if if c.checkable else f"cannot be checked: {c.reason}",
        }
        for c in (CLAIMS if claims is None else claims)
    ]
    return markdown(pd.DataFrame(rows))


def main(argv=None) -> int:
    """``python -m intruder.paper.claims`` writes the rule list (docs/claims_rules.md)."""
    import argparse

    p = argparse.ArgumentParser(
        description="the paper's claims and their rules (docs/claims_rules.md)"
    )
    p.add_argument("--out", help="write the rule list there (default: standard output)")
    a = p.parse_args(argv)
    text = (
        "# The claims' rules\n\nGenerated by `python -m intruder.paper.claims --out docs/claims_rules.md` "
        "from `intruder.paper.claims.CLAIMS`; how they are applied: [claims.md](claims.md).\n\n"
        + rules_markdown()
    )
    if a.out:
        from pathlib import Path

        Path(a.out).write_text(text)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
