"""The paper's quantitative claims (Sections 2.2.3, 4.1-4.4 and 5) checked against a study.

Each row is (section, claim with its rule, our value, verdict, spread). The verdict is one
of "reproduced", "partly", "not reproduced" or "not tested" (the study lacks the cases or
the columns the claim needs). Every verdict is computed from the means over packings;
the *spread* column says whether the packing-to-packing spread could change it:

- a rule on a value v with standard deviation s (over packings; a ratio or difference
  of two means carries both their sds) is evaluated at v - s, v and v + s; if the three
  verdicts differ the row is marked "spread could flip";
- a trend counts the neighbouring pairs that move the claimed way; a pair whose
  difference is smaller than its combined sd is uncertain, and the share is recomputed
  with every uncertain pair counted against and for the claim;
- an argmax claim ("largest for the stiffest spring") counts a rate as a hit when the
  claimed case is within ``ARGMAX_TOL`` (relative) of the largest, so ties count; with
  the spread, within the tolerance plus the sds;
- with one packing per case (n = 1) the spread is not measured: "n = 1".

The normalised-work claims exclude the trivial limit: a bed that takes ~100 % everywhere
satisfies "at least 60 %" but not "80 % on average", whose partly band ends at 95 %.

The F_intr readings (docs/reconciliation.md) are judged against Fig. 6b (the force on the
intruder a small share of T at slow rates, negligible for the stiff spring, a larger
share at high rates) and Fig. 9b (normalised work 1 - <F_intr>/<T>: ~80 % on average,
~100 % at (0.25 m/s, 100 kN/m), ~60 % at (32 m/s, 100 kN/m)).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..tables import markdown

ARGMAX_TOL = 0.05      # ties: within 5 % of the largest counts as the largest
TREND_OK, TREND_PARTLY = 0.9, 0.6
NAN = float("nan")

READINGS = {  # name: (share column, normalised-work column, text)
    "eq4": ("share_eq4", "w_bulk_fraction_eq4", "Eq. 4 (the full contact sum)"),
    "damping": ("share_damping", "w_bulk_fraction_damping", "its dashpot part (Eq. 2's -γv terms)"),
    "neighbours": ("share_neighbours", "w_bulk_fraction_neighbours", "the net contact force on its neighbours"),
    "dissipation": (None, "w_bulk_fraction_dissipation", "the dissipation at its own contacts"),
}


def _case(agg, k, v):
    row = agg[(agg["K"] == k) & (agg["V"] == v)]
    return None if row.empty else row.iloc[0]


def _get(row, col):
    """(mean, sd, n) of a column of an aggregate row; NaN where absent. n counts the packings
    in which the measure is defined (`<col>_n`), where the aggregate says so."""
    if row is None or col not in row.index:
        return NAN, NAN, 0
    sd = row[col + "_sd"] if col + "_sd" in row.index else NAN
    n = row[col + "_n"] if col + "_n" in row.index else row.get("n", 1)
    return float(row[col]), float(sd), int(n)


def _fmt(mean, sd, n, scale=1.0, unit="", digits=3):
    if not np.isfinite(mean):
        return "—"
    s = f"{mean * scale:.{digits}g}"
    if np.isfinite(sd):
        s += f" ± {sd * scale:.2g}"
    return s + (f" {unit}" if unit else "") + f" (n = {n})"


def _spread_verdict(rule, mean, sd, n):
    """(verdict, spread) of a rule on a value with its sd."""
    if not np.isfinite(mean):
        return "not tested", "—"
    v0 = rule(mean)
    if n <= 1 or not np.isfinite(sd):
        return v0, "n = 1"
    flips = {rule(mean - sd), rule(mean + sd)} - {v0}
    return v0, "spread could flip" if flips else "robust"


def _ratio(a, b):
    """a / b of two (mean, sd, n) with the sd propagated (independent, first order)."""
    (ma, sa, na), (mb, sb, nb) = a, b
    if not (np.isfinite(ma) and np.isfinite(mb)) or mb == 0:
        return NAN, NAN, 0
    r = ma / mb
    sr = abs(r) * np.hypot(sa / ma if ma else 0.0, sb / mb) if np.isfinite(sa) and np.isfinite(sb) else NAN
    return r, sr, min(na, nb)


def _pooled_sd(rows, col, scale):
    """The packing spread of a mean of col / scale over several cases: the root mean square of
    the cases' own sds (NaN with one packing)."""
    if col + "_sd" not in rows:
        return NAN
    sd = (rows[col + "_sd"] / scale).to_numpy(dtype=float)
    return float(np.sqrt(np.mean(sd ** 2))) if np.isfinite(sd).all() else NAN


def _band(ok_lo, ok_hi, partly_lo, partly_hi):
    def rule(x):
        if ok_lo <= x <= ok_hi:
            return "reproduced"
        return "partly" if partly_lo <= x <= partly_hi else "not reproduced"
    return rule


def _trend_rule(frac):
    return "reproduced" if frac >= TREND_OK else "partly" if frac >= TREND_PARTLY else "not reproduced"


def _trend(agg, col, by, increasing=True):
    """Share of neighbouring pairs along `by` (within each value of the other key) that
    move the claimed way: (at the means, counting uncertain pairs against, for, pairs)."""
    if col not in agg:
        return NAN, NAN, NAN, 0
    other = "K" if by == "V" else "V"
    good = sure = possible = total = 0
    for _, g in agg.groupby(other):
        g = g.sort_values(by)
        vals = g[col].to_numpy(dtype=float)
        sds = g[col + "_sd"].to_numpy(dtype=float) if col + "_sd" in g else np.full(len(vals), np.nan)
        sds = np.where(np.isfinite(sds), sds, 0.0)
        for a in range(len(vals) - 1):
            if not (np.isfinite(vals[a]) and np.isfinite(vals[a + 1])):
                continue
            d = vals[a + 1] - vals[a]
            d = d if increasing else -d
            s = np.hypot(sds[a], sds[a + 1])
            total += 1
            good += d > 0
            sure += d > s
            possible += d > -s
    if total == 0:
        return NAN, NAN, NAN, 0
    return good / total, sure / total, possible / total, total


def _trend_row(add, section, claim, agg, col, by, increasing=True):
    frac, lo, hi, total = _trend(agg, col, by, increasing)
    if total == 0:
        add(section, claim, "—", "not tested", "—")
        return
    v = _trend_rule(frac)
    n = int(agg["n"].min()) if "n" in agg else 1
    spread = "n = 1" if n <= 1 else ("spread could flip" if {_trend_rule(lo), _trend_rule(hi)} - {v} else "robust")
    add(section, claim, f"{100 * frac:.0f} % of {total} pairs ({100 * lo:.0f}-{100 * hi:.0f} % within the spread)",
        v, spread)


def _argmax_share(agg, col, by_group, target, largest=True):
    """Share of groups (values of `by_group`) in which the case K == target is the largest
    (smallest) within ARGMAX_TOL, ties counted: (at the means, with the spread, groups, ties)."""
    hits = hits_spread = ties = groups = 0
    for _, g in agg.groupby(by_group):
        if len(g) < 2 or not (g["K"] == target).any() or col not in g:
            continue
        groups += 1
        vals = g[col].to_numpy(dtype=float)
        sds = g[col + "_sd"].to_numpy(dtype=float) if col + "_sd" in g else np.zeros(len(vals))
        sds = np.where(np.isfinite(sds), sds, 0.0)
        t = int(np.flatnonzero(g["K"].to_numpy() == target)[0])
        best = vals.max() if largest else vals.min()
        ib = int(np.argmax(vals) if largest else np.argmin(vals))
        tol = ARGMAX_TOL * abs(best)
        gap = (best - vals[t]) if largest else (vals[t] - best)
        hit = gap <= tol
        hits += hit
        ties += hit and ib != t
        hits_spread += gap <= tol + np.hypot(sds[t], sds[ib])
    if groups == 0:
        return NAN, NAN, 0, 0
    return hits / groups, hits_spread / groups, groups, ties


def _k_spread(agg, col, cond):
    """Mean over rates of (max - min) / mean across k, for rates satisfying cond."""
    sub = agg[cond(agg["V"])]
    if col not in sub or sub.empty:
        return NAN
    s = sub.groupby("V")[col].agg(lambda w: (w.max() - w.min()) / w.mean() if len(w) > 1 else np.nan)
    s = s.dropna()
    return float(s.mean()) if len(s) else NAN


def fig3_peaks(series: pd.DataFrame) -> dict:
    """Large tension peaks of a calibration drag (local maxima above mean + 1 sd, at least
    2 cm of travel apart) and the slope of their heights along the box."""
    t = series["tension_N"].to_numpy()
    x = series["intruder_x_m"].to_numpy()
    thr = t.mean() + t.std()
    from scipy.signal import find_peaks
    idx, _ = find_peaks(t, height=thr)  # local maxima above the threshold (a plateau: its middle)
    # find_peaks' `distance` counts samples; the separation rule is in travel, which the
    # intruder covers unevenly (stick-slip): merge maxima closer than 2 cm, keeping the higher
    peaks = []
    for i in idx:
        if peaks and x[i] - x[peaks[-1]] < 0.02:
            if t[i] > t[peaks[-1]]:
                peaks[-1] = i
            continue
        peaks.append(i)
    out = {"peaks": len(peaks), "slope_N_per_m": NAN, "first_half_mean_N": NAN, "second_half_mean_N": NAN}
    if len(peaks) >= 3:
        px, pt = x[peaks], t[peaks]
        out["slope_N_per_m"] = float(np.polyfit(px, pt, 1)[0])
        mid = 0.5 * (x.min() + x.max())
        if (px < mid).any() and (px >= mid).any():
            out["first_half_mean_N"] = float(pt[px < mid].mean())
            out["second_half_mean_N"] = float(pt[px >= mid].mean())
    return out


def check_all(agg: pd.DataFrame, calibration: pd.DataFrame | None = None) -> pd.DataFrame:
    rows = []

    def add(section, claim, value, verdict, spread="—"):
        rows.append({"section": section, "claim": claim, "ours": value, "verdict": verdict, "spread": spread})

    def value_row(section, claim, triple, rule, scale=1.0, unit="", digits=3):
        v, s = _spread_verdict(rule, *triple)
        add(section, claim, _fmt(*triple, scale=scale, unit=unit, digits=digits), v, s)

    ks = sorted(agg["K"].unique()) if not agg.empty else []
    kmin, kmax = (ks[0], ks[-1]) if ks else (None, None)

    # ---- 4.1: time histories -------------------------------------------------------
    c1, c100 = _case(agg, 1000, 0.25), _case(agg, 100000, 0.25)
    value_row("4.1", "mean tension ≈ 0.4 kN at v = 0.25 m/s, k = 1 kN/m (rule: within 25 %; partly 50 %)",
              _get(c1, "mean_tension_N"), _band(300, 500, 200, 600), 1e-3, "kN")
    value_row("4.1", "mean tension at 100 kN/m similar to 1 kN/m at 0.25 m/s (rule: ratio 0.75-1.33; partly 0.5-2)",
              _ratio(_get(c100, "mean_tension_N"), _get(c1, "mean_tension_N")), _band(0.75, 1.33, 0.5, 2.0))
    value_row("4.1", "traverse time at k = 100 kN/m ≈ half of k = 1 kN/m at 0.25 m/s (rule: ratio 0.4-0.6; partly 0.3-0.75)",
              _ratio(_get(c100, "traverse_time_s"), _get(c1, "traverse_time_s")), _band(0.4, 0.6, 0.3, 0.75))
    c8 = _case(agg, 1000, 8)
    value_row("Fig. 5", "8 m/s, 1 kN/m: the intruder is still in the box at t = 0.26 s (rule: traverse ≥ 0.26 s; partly ≥ 0.13 s)",
              _get(c8, "traverse_time_s"), lambda x: "reproduced" if x >= 0.26 else "partly" if x >= 0.13 else "not reproduced",
              unit="s")
    value_row("Fig. 5", "8 m/s, 1 kN/m: spring extension ≈ 1.9 m (T ≈ 1.9 kN) in the drag (rule: max extension 1.4-2.4 m; partly 0.95-3.8 m)",
              _get(c8, "max_extension_m"), _band(1.4, 2.4, 0.95, 3.8), unit="m")

    fast_stiff = agg[(agg["V"] > 1) & (agg["K"] >= 10000)]
    if not fast_stiff.empty:
        frac = float(fast_stiff["stick_slip"].mean())
        sd = float(fast_stiff["stick_slip_sd"].mean()) if "stick_slip_sd" in fast_stiff else NAN
        value_row("4.1, 5", "no stick-slip for stiff springs (k ≥ 10 kN/m) at > 1 m/s (rule: in ≤ 10 % of those runs; partly ≤ 30 %)",
                  (frac, sd, int(fast_stiff["n"].min())),
                  lambda f: "reproduced" if f <= 0.1 else "partly" if f <= 0.3 else "not reproduced", 100, "%")
    else:
        add("4.1, 5", "no stick-slip for stiff springs (k ≥ 10 kN/m) at > 1 m/s", "—", "not tested")
    slow_soft = agg[(agg["V"] <= 1) & (agg["K"] <= 1000)]
    if not slow_soft.empty:
        value_row("4.1, 5", "stick-slip for soft springs (k ≤ 1 kN/m) at ≤ 1 m/s (rule: in ≥ 90 % of those runs; partly ≥ 50 %)",
                  (float(slow_soft["stick_slip"].mean()), float(slow_soft["stick_slip_sd"].mean())
                   if "stick_slip_sd" in slow_soft else NAN, int(slow_soft["n"].min())),
                  lambda f: "reproduced" if f >= 0.9 else "partly" if f >= 0.5 else "not reproduced", 100, "%")
    else:
        add("4.1, 5", "stick-slip for soft springs (k ≤ 1 kN/m) at ≤ 1 m/s", "—", "not tested")
    _trend_row(add, "4.1, 5", "softer springs give longer sticks (mean stick duration falls with k, v ≤ 1 m/s)",
               agg[agg["V"] <= 1], "mean_stick_duration_s", "K", increasing=False)
    _trend_row(add, "4.1, 5", "softer springs prolong the traverse (traverse time falls with k)",
               agg, "traverse_time_s", "K", increasing=False)

    # ---- Fig. 6b: the force on the intruder as a share of T, per F_intr reading ----------
    c32 = _case(agg, 1000, 32)
    for name, (share_col, _, text) in READINGS.items():
        if share_col is None:
            continue
        value_row("4.1, Fig. 6b", f"F_intr as {text}: a small share of T at (0.25 m/s, 1 kN/m) (rule: share < 0.3; partly < 0.6)",
                  _get(c1, share_col), lambda s: "reproduced" if s < 0.3 else "partly" if s < 0.6 else "not reproduced", digits=2)
        value_row("4.1, Fig. 6b", f"F_intr as {text}: negligible at (0.25 m/s, 100 kN/m) (rule: share < 0.1; partly < 0.3)",
                  _get(c100, share_col), lambda s: "reproduced" if s < 0.1 else "partly" if s < 0.3 else "not reproduced", digits=2)
        fast = c32 if c32 is not None else _case(agg, 1000, agg["V"].max()) if not agg.empty else None
        vfast = fast["V"] if fast is not None else 32
        value_row("4.1, Fig. 6b", f"F_intr as {text}: a larger share of T at {vfast:g} m/s than at 0.25 m/s (k = 1 kN/m; rule: ratio > 1.5; partly > 1)",
                  _ratio(_get(fast, share_col), _get(c1, share_col)),
                  lambda r: "reproduced" if r > 1.5 else "partly" if r > 1.0 else "not reproduced", digits=2)

    # ---- Fig. 6c: chains ---------------------------------------------------------------
    ss = agg[agg["stick_slip"] > 0.5] if "stick_slip" in agg else agg.iloc[0:0]
    for col_slip, col_stick, claim, rule in (
            ("short_chains_slip", "short_chains_stick", "short chains spike during slips (slip / stick mean short-chain count; rule: > 1.2; partly > 1)",
             lambda r: "reproduced" if r > 1.2 else "partly" if r > 1.0 else "not reproduced"),
            ("long_chains_slip", "long_chains_stick", "long chains do not vary with the stick-slip (slip / stick mean long-chain count; rule: 0.8-1.25; partly 0.6-1.6)",
             _band(0.8, 1.25, 0.6, 1.6))):
        if not ss.empty and col_slip in ss and col_stick in ss:
            r = (ss[col_slip] / ss[col_stick]).replace([np.inf, -np.inf], np.nan).dropna()
            n = int(ss["n"].min())
            value_row("4.1, Fig. 6c", claim, (float(r.mean()), float(r.std(ddof=1)) if len(r) > 1 else NAN, n), rule, digits=2)
        else:
            add("4.1, Fig. 6c", claim, "no stick-slip case" if ss.empty else "—", "not tested")
    value_row("4.1, Fig. 6c", "fewer long chains at (0.25 m/s, 100 kN/m) than at (0.25 m/s, 1 kN/m) (rule: ratio < 1; partly < 1.1)",
              _ratio(_get(c100, "mean_long_chains"), _get(c1, "mean_long_chains")),
              lambda r: "reproduced" if r < 1.0 else "partly" if r < 1.1 else "not reproduced", digits=2)
    cf = c32 if c32 is not None else None
    value_row("4.1, Fig. 6c", "32 m/s, 1 kN/m: a large initial spike of short chains (early peak / initial count; rule: > 1.5; partly > 1.2)",
              _ratio(_get(cf, "short_chains_early_peak"), _get(cf, "short_chains_initial")),
              lambda r: "reproduced" if r > 1.5 else "partly" if r > 1.2 else "not reproduced", digits=2)
    value_row("4.1, Fig. 6c", "32 m/s, 1 kN/m: short chains do not return to their initial number (window mean / initial; rule: outside 0.8-1.25)",
              _ratio(_get(cf, "short_chains_window_mean"), _get(cf, "short_chains_initial")),
              lambda r: "not reproduced" if 0.8 <= r <= 1.25 else "reproduced", digits=2)

    # ---- 4.2: Froude number and solid fraction --------------------------------------------
    _trend_row(add, "4.2", "Fr rises with the drag rate", agg, "mean_froude", "V", True)
    if len(ks) > 1:
        share, share_s, groups, ties = _argmax_share(agg, "mean_froude", "V", kmax, largest=True)
        v = "reproduced" if share >= TREND_OK else "partly" if share >= TREND_PARTLY else "not reproduced"
        vs = "reproduced" if share_s >= TREND_OK else "partly" if share_s >= TREND_PARTLY else "not reproduced"
        n = int(agg["n"].min())
        add("4.2", f"Fr is largest for the stiffest spring (rule: at ≥ 90 % of the rates within {100 * ARGMAX_TOL:.0f} % of the largest, ties counted)",
            f"at {100 * share:.0f} % of {groups} rates ({ties} ties; {100 * share_s:.0f} % within the spread)", v,
            "n = 1" if n <= 1 else ("spread could flip" if vs != v else "robust"))
        low, high = _k_spread(agg, "mean_froude", lambda v: v <= 1), _k_spread(agg, "mean_froude", lambda v: v > 1)
        ok = np.isfinite(low) and np.isfinite(high)
        add("4.2", "Fr depends weakly on k at ≤ 1 m/s and strongly above (relative spread across k; rule: above > 2 × below)",
            f"{low:.2f} at ≤ 1 m/s, {high:.2f} above" if ok else "—",
            ("reproduced" if high > 2 * low else "partly" if high > low else "not reproduced") if ok else "not tested")
    else:
        add("4.2", "Fr is largest for the stiffest spring", "—", "not tested")
        add("4.2", "Fr depends weakly on k at ≤ 1 m/s and strongly above", "—", "not tested")
    slow = agg[agg["V"] <= 1]
    if not slow.empty and "mean_intruder_speed_m_s" in slow:
        r = slow["mean_intruder_speed_m_s"] / slow["V"]
        value_row("4.2", "at ≤ 1 m/s the intruder matches the drag rate (mean speed / V; rule: 0.9-1.1; partly 0.75-1.25)",
                  (float(r.mean()), _pooled_sd(slow, "mean_intruder_speed_m_s", slow["V"]), int(slow["n"].min())),
                  _band(0.9, 1.1, 0.75, 1.25), digits=2)
    else:
        add("4.2", "at ≤ 1 m/s the intruder matches the drag rate", "—", "not tested")
    fast_soft = agg[(agg["V"] >= 8) & (agg["K"] <= 1000)]
    if not fast_soft.empty and "mean_intruder_speed_m_s" in fast_soft:
        r = fast_soft["mean_intruder_speed_m_s"] / fast_soft["V"]
        value_row("4.2", "at ≥ 8 m/s soft springs (k ≤ 1 kN/m) do not bring the intruder to the drag rate (mean speed / V; rule: < 0.8; partly < 0.95)",
                  (float(r.mean()), _pooled_sd(fast_soft, "mean_intruder_speed_m_s", fast_soft["V"]),
                   int(fast_soft["n"].min())),
                  lambda x: "reproduced" if x < 0.8 else "partly" if x < 0.95 else "not reproduced", digits=2)
    else:
        add("4.2", "at ≥ 8 m/s soft springs do not bring the intruder to the drag rate", "—", "not tested")
    slow2 = agg[agg["V"] <= 2]
    if not slow2.empty:
        sd = float(np.sqrt((slow2["mean_solid_fraction_sd"] ** 2).mean())) if "mean_solid_fraction_sd" in slow2 else NAN
        value_row("4.2", "solid fraction ≈ 0.6 for v ≤ 2 m/s (rule: 0.57-0.63; partly 0.54-0.66)",
                  (float(slow2["mean_solid_fraction"].mean()), sd, int(slow2["n"].min())), _band(0.57, 0.63, 0.54, 0.66))
    else:
        add("4.2", "solid fraction ≈ 0.6 for v ≤ 2 m/s", "—", "not tested")
    hi = agg[agg["mean_froude"] > 5]
    if not hi.empty and not slow2.empty:
        d = float(slow2["mean_solid_fraction"].mean() - hi["mean_solid_fraction"].mean())
        sd = (float(np.hypot(slow2["mean_solid_fraction_sd"].mean(), hi["mean_solid_fraction_sd"].mean()))
              if "mean_solid_fraction_sd" in agg else NAN)
        value_row("4.2", "solid fraction lower where Fr > 5 (difference to v ≤ 2 m/s; rule: > 0)",
                  (d, sd, int(agg["n"].min())), lambda x: "reproduced" if x > 0 else "not reproduced", digits=2)
    else:
        add("4.2", "solid fraction lower where Fr > 5", "no case with Fr > 5" if hi.empty else "—", "not tested")
    if any(k > 100000 for k in ks):
        top = max(ks)
        r = []
        for v, g in agg.groupby("V"):
            a, b = _case(agg, top, v), _case(agg, 100000, v)
            if a is not None and b is not None:
                r.append(abs(a["mean_froude"] / b["mean_froude"] - 1))
        value_row("2.3, 4.2", f"k > 100 kN/m adds nothing (|Fr({top / 1000:g} kN/m) / Fr(100 kN/m) - 1|; rule: < 0.05; partly < 0.15)",
                  (float(np.mean(r)), NAN, int(agg["n"].min())) if r else (NAN, NAN, 0),
                  lambda x: "reproduced" if x < 0.05 else "partly" if x < 0.15 else "not reproduced", digits=2)
    else:
        add("2.3, 4.2", "k > 100 kN/m adds nothing to the flow (Fr)", "no case with k > 100 kN/m", "not tested")

    # ---- 4.3: maxima -------------------------------------------------------------------
    _trend_row(add, "4.3", "maximum tension rises with the drag rate", agg, "max_tension_N", "V", True)
    _trend_row(add, "4.3", "maximum tension rises with k", agg, "max_tension_N", "K", True)
    _trend_row(add, "4.3", "maximum force on the intruder rises with the drag rate", agg, "max_intruder_force_N", "V", True)
    for v, largest, text in ((0.25, True, "max intruder force at 0.25 m/s is largest for the softest spring"),
                             (32, False, "max intruder force at 32 m/s is smallest for the softest spring")):
        sub = agg[agg["V"] == v]
        if len(sub) > 1 and kmin is not None and (sub["K"] == kmin).any():
            share, share_s, groups, ties = _argmax_share(sub, "max_intruder_force_N", "V", kmin, largest=largest)
            n = int(sub["n"].min())
            v0 = "reproduced" if share == 1 else "not reproduced"
            vs = "reproduced" if share_s == 1 else "not reproduced"
            add("4.3", f"{text} (k = {kmin / 1000:g} kN/m; rule: within {100 * ARGMAX_TOL:.0f} % of the extreme, ties counted)",
                ", ".join(f"{k / 1000:g}: {f:.3g} N" for k, f in zip(sub["K"], sub["max_intruder_force_N"]))
                + (" (a tie)" if ties else ""), v0, "n = 1" if n <= 1 else ("spread could flip" if vs != v0 else "robust"))
        else:
            add("4.3", text, "—", "not tested")
    if len(ks) > 1:
        def frange(k):
            g = agg[agg["K"] == k]["max_intruder_force_N"]
            return float(g.max() - g.min()) if len(g) > 1 else NAN
        r = frange(kmax) / frange(kmin) if frange(kmin) else NAN
        add("4.3", f"the range of intruder forces over the rates grows with k (range at {kmax / 1000:g} / at {kmin / 1000:g} kN/m; rule: > 2; partly > 1)",
            f"{r:.2f}" if np.isfinite(r) else "—",
            ("reproduced" if r > 2 else "partly" if r > 1 else "not reproduced") if np.isfinite(r) else "not tested",
            "n = 1" if int(agg["n"].min()) <= 1 else "—")
        hi_rates = agg[agg["V"] >= 8]
        a = [(_case(hi_rates, kmax, v), _case(hi_rates, kmin, v)) for v in sorted(hi_rates["V"].unique())]
        a = [(x, y) for x, y in a if x is not None and y is not None]
        if a:
            ratios = [x["max_intruder_force_N"] / y["max_intruder_force_N"] for x, y in a]
            value_row("4.3", "stiff springs (100 kN/m) feel almost an order of magnitude stronger intruder forces than soft ones at high rates (≥ 8 m/s; rule: ratio 5-20; partly 3-30)",
                      (float(np.mean(ratios)), float(np.std(ratios, ddof=1)) if len(ratios) > 1 else NAN,
                       int(agg["n"].min())), _band(5, 20, 3, 30), digits=2)
        else:
            add("4.3", "stiff springs feel ~10x stronger intruder forces at high rates", "—", "not tested")

    # ---- 4.4: work -----------------------------------------------------------------------
    if len(ks) > 1:
        low, high = _k_spread(agg, "w_bulk_J", lambda v: v <= 1), _k_spread(agg, "w_bulk_J", lambda v: v >= 2)
        ok = np.isfinite(low) and np.isfinite(high)
        add("4.4", "work on the assembly ≈ constant in k at ≤ 1 m/s, diverging at ≥ 2 m/s (relative spread across k; rule: above > 2 × below and below < 0.3)",
            f"{low:.2f} at ≤ 1 m/s, {high:.2f} at ≥ 2 m/s" if ok else "—",
            ("reproduced" if high > 2 * low and low < 0.3 else "partly" if high > low else "not reproduced") if ok else "not tested")
    _trend_row(add, "4.4", "stiffer springs dissipate more at high rates (W_bulk rises with k at ≥ 2 m/s)",
               agg[agg["V"] >= 2], "w_bulk_J", "K", True)

    def work_rows(col, reading):
        if col not in agg or agg[col].isna().all():
            for text in ("≈ 80 % on average", "≥ 60 % everywhere", "≈ 100 % at (0.25 m/s, 100 kN/m)",
                         "≈ 60 % at (32 m/s, 100 kN/m)", "falls with the drag rate"):
                add("4.4, 5", f"normalised work {text} ({reading})", "—", "not tested")
            return
        n = int(agg["n"].min())
        sd = float(np.sqrt((agg[col + "_sd"] ** 2).mean())) if col + "_sd" in agg else NAN
        # partly ends at 95 %: ~100 % everywhere is the trivial limit, not the paper's 80 %
        value_row("4.4, 5", f"normalised work ≈ 80 % on average ({reading}; rule: 70-90 %; partly 60-95 %)",
                  (float(agg[col].mean()), sd, n), _band(0.7, 0.9, 0.6, 0.95), 100, "%")
        low, high = float(agg[col].min()), float(agg[col].max())
        rule = (lambda lo_hi: "not reproduced" if lo_hi[1] > 1.0 or lo_hi[0] < 0.5
                else "reproduced" if lo_hi[0] >= 0.6 else "partly")
        v = rule((low, high))
        spread = "n = 1" if n <= 1 or not np.isfinite(sd) else (
            "spread could flip" if {rule((low - sd, high + sd)), rule((low + sd, high - sd))} - {v} else "robust")
        add("4.4, 5", f"normalised work ≥ 60 % everywhere ({reading}; rule: all within [0.6, 1])",
            f"{100 * low:.0f} % to {100 * high:.0f} %", v, spread)
        for vv, target, text in ((0.25, 1.0, "≈ 100 % at (0.25 m/s, 100 kN/m)"), (32, 0.6, "≈ 60 % at (32 m/s, 100 kN/m)")):
            value_row("4.4", f"normalised work {text} ({reading}; rule: within 0.1, partly 0.2)",
                      _get(_case(agg, 100000, vv), col), _band(target - 0.1, target + 0.1, target - 0.2, target + 0.2), 100, "%")
        _trend_row(add, "4.4", f"normalised work falls with the drag rate ({reading})", agg, col, "V", increasing=False)

    work_rows("w_bulk_fraction", "energy reading")
    work_rows("w_bulk_fraction_literal", "literal reading")
    for name in ("damping", "neighbours", "dissipation"):
        _, col, text = READINGS[name]
        work_rows(col, f"F_intr as {text}")

    if len(ks) > 1 and "w_bulk_fraction" in agg:
        def erange(k):
            g = agg[agg["K"] == k]["w_bulk_fraction"]
            return float(g.max() - g.min()) if len(g) > 1 else NAN
        rs, rf = erange(kmax), erange(kmin)
        ok = np.isfinite(rs) and np.isfinite(rf)
        add("4.4", f"efficiency range over the rates ≈ 40 % for the stiffest, ≈ 20 % for the softest spring (energy reading; rule: each within 10 points; partly: stiff > soft)",
            f"{100 * rs:.0f} % ({kmax / 1000:g} kN/m), {100 * rf:.0f} % ({kmin / 1000:g} kN/m)" if ok else "—",
            ("reproduced" if abs(rs - 0.4) <= 0.1 and abs(rf - 0.2) <= 0.1 else "partly" if rs > rf else "not reproduced")
            if ok else "not tested", "n = 1" if int(agg["n"].min()) <= 1 else "—")

    # ---- 2.2.3: calibration (Fig. 3) ------------------------------------------------------
    if calibration is not None and len(calibration):
        p = fig3_peaks(calibration)
        add("2.2.3, Fig. 3", "calibration drag: several relatively large force peaks (rule: ≥ 3 peaks above mean + 1 sd)",
            f"{p['peaks']} peaks", "reproduced" if p["peaks"] >= 3 else "not reproduced", "one drag")
        ok = np.isfinite(p["first_half_mean_N"])
        add("2.2.3, Fig. 3", "calibration drag: the peaks decay along the box (rule: second-half peaks < 0.8 × first-half; partly < 1)",
            f"{p['first_half_mean_N']:.3g} N → {p['second_half_mean_N']:.3g} N (slope {p['slope_N_per_m']:.3g} N/m)" if ok else "—",
            ("reproduced" if p["second_half_mean_N"] < 0.8 * p["first_half_mean_N"] else "partly"
             if p["second_half_mean_N"] < p["first_half_mean_N"] else "not reproduced") if ok else "not tested", "one drag")
    else:
        add("2.2.3, Fig. 3", "calibration drag: several relatively large force peaks", "no calibration drag given", "not tested")
        add("2.2.3, Fig. 3", "calibration drag: the peaks decay along the box", "no calibration drag given", "not tested")
    return pd.DataFrame(rows)


def to_markdown(table: pd.DataFrame) -> str:
    return markdown(table[["section", "claim", "ours", "verdict", "spread"]])


def summary(table: pd.DataFrame) -> str:
    c = table["verdict"].value_counts()
    flips = int((table["spread"] == "spread could flip").sum())
    return (f"{len(table)} claims: reproduced {c.get('reproduced', 0)}, partly {c.get('partly', 0)}, "
            f"not reproduced {c.get('not reproduced', 0)}, not tested {c.get('not tested', 0)}; "
            f"{flips} verdict(s) the spread over packings could flip")
