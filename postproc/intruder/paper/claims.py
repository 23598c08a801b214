"""The paper's quantitative claims (Sections 4.1-4.4 and 5) checked against a study.

Each check returns (claim, our value, verdict) with verdict one of
"reproduced", "partly", "not reproduced" or "not tested" (the study lacks the
cases the claim needs). Values are means over packings with their standard
deviation where a single case is quoted. The rules are stated per claim.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..tables import markdown


def _case(agg, k, v):
    row = agg[(agg["K"] == k) & (agg["V"] == v)]
    return None if row.empty else row.iloc[0]


def _fmt(row, col, scale=1.0, unit=""):
    sd = row.get(col + "_sd", np.nan)
    s = f"{row[col] * scale:.3g}"
    if np.isfinite(sd):
        s += f" ± {sd * scale:.2g}"
    return s + (f" {unit}" if unit else "") + f" (n = {int(row['n'])})"


def _within(value, target, rel_ok, rel_partly):
    err = abs(value - target) / abs(target)
    return "reproduced" if err <= rel_ok else "partly" if err <= rel_partly else "not reproduced"


def _trend(agg, col, by, increasing=True):
    """Fraction of neighbouring pairs (along `by`, within each other key) that move the claimed way."""
    other = "K" if by == "V" else "V"
    good = total = 0
    for _, g in agg.groupby(other):
        vals = g.sort_values(by)[col].to_numpy()
        if len(vals) < 2:
            continue
        diff = np.diff(vals)
        good += int(np.sum(diff > 0 if increasing else diff < 0))
        total += len(diff)
    return (good / total, total) if total else (np.nan, 0)


def _trend_verdict(frac, total):
    if total == 0:
        return "not tested"
    return "reproduced" if frac >= 0.9 else "partly" if frac >= 0.6 else "not reproduced"


def check_all(agg: pd.DataFrame) -> pd.DataFrame:
    rows = []

    def add(section, claim, value, verdict):
        rows.append({"section": section, "claim": claim, "ours": value, "verdict": verdict})

    c = _case(agg, 1000, 0.25)
    add("4.1", "mean tension ≈ 0.4 kN at v = 0.25 m/s, k = 1 kN/m (rule: within 25 %; partly 50 %)",
        _fmt(c, "mean_tension_N", 1e-3, "kN") if c is not None else "—",
        _within(c["mean_tension_N"], 400.0, 0.25, 0.5) if c is not None else "not tested")

    c1, c100 = _case(agg, 1000, 0.25), _case(agg, 100000, 0.25)
    if c1 is not None and c100 is not None:
        ratio = c100["traverse_time_s"] / c1["traverse_time_s"]
        add("4.1", "traverse time at k = 100 kN/m ≈ half of k = 1 kN/m at 0.25 m/s (rule: ratio 0.4-0.6; partly 0.3-0.75)",
            f"ratio {ratio:.2f}", "reproduced" if 0.4 <= ratio <= 0.6 else "partly" if 0.3 <= ratio <= 0.75 else "not reproduced")
    else:
        add("4.1", "traverse time at k = 100 kN/m ≈ half of k = 1 kN/m at 0.25 m/s", "—", "not tested")

    fast_stiff = agg[(agg["V"] > 1) & (agg["K"] >= 10000)]
    if not fast_stiff.empty:
        frac = fast_stiff["stick_slip"].mean()
        add("4.1, 5", "no stick-slip for stiff springs (k >= 10 kN/m) at > 1 m/s (rule: stick-slip in <= 10 % of those runs)",
            f"stick-slip in {100 * frac:.0f} % of {len(fast_stiff)} cases",
            "reproduced" if frac <= 0.1 else "partly" if frac <= 0.3 else "not reproduced")
    else:
        add("4.1, 5", "no stick-slip for stiff springs at > 1 m/s", "—", "not tested")

    frac, total = _trend(agg[agg["V"] <= 1], "mean_stick_duration_s", "K", increasing=False)
    add("4.1, 5", "softer springs give longer sticks (mean stick duration falls with k, v <= 1 m/s)",
        f"{100 * frac:.0f} % of {total} neighbouring pairs" if total else "—", _trend_verdict(frac, total))

    frac, total = _trend(agg, "mean_froude", "V", increasing=True)
    add("4.2", "Fr rises with the drag rate", f"{100 * frac:.0f} % of {total} pairs" if total else "—",
        _trend_verdict(frac, total))

    best = agg.loc[agg.groupby("V")["mean_froude"].idxmax()] if not agg.empty else agg
    if len(agg["K"].unique()) > 1 and not best.empty:
        share = float(np.mean(best["K"] == agg["K"].max()))
        add("4.2", "Fr is largest for the stiffest spring", f"at {100 * share:.0f} % of the rates",
            "reproduced" if share >= 0.9 else "partly" if share >= 0.6 else "not reproduced")
    else:
        add("4.2", "Fr is largest for the stiffest spring", "—", "not tested")

    def spread(sub):
        s = sub.groupby("V")["mean_froude"].agg(lambda f: (f.max() - f.min()) / f.mean())
        return float(s.mean()) if len(s) else np.nan
    if len(agg["K"].unique()) > 1:
        low, high = spread(agg[agg["V"] <= 1]), spread(agg[agg["V"] > 1])
        ok = np.isfinite(low) and np.isfinite(high)
        add("4.2", "Fr depends weakly on k at <= 1 m/s and strongly above (spread across k, relative)",
            f"{low:.2f} at <= 1 m/s, {high:.2f} above" if ok else "—",
            ("reproduced" if high > 2 * low else "partly" if high > low else "not reproduced") if ok else "not tested")

    slow = agg[agg["V"] <= 2]
    if not slow.empty:
        phi = slow["mean_solid_fraction"].mean()
        add("4.2", "solid fraction ≈ 0.6 for v <= 2 m/s (rule: 0.57-0.63; partly 0.54-0.66)", f"{phi:.3f}",
            "reproduced" if abs(phi - 0.6) <= 0.03 else "partly" if abs(phi - 0.6) <= 0.06 else "not reproduced")
    hi = agg[agg["mean_froude"] > 5]
    if not hi.empty and not slow.empty:
        add("4.2", "solid fraction lower where Fr > 5", f"{hi['mean_solid_fraction'].mean():.3f} vs {slow['mean_solid_fraction'].mean():.3f}",
            "reproduced" if hi["mean_solid_fraction"].mean() < slow["mean_solid_fraction"].mean() else "not reproduced")
    else:
        add("4.2", "solid fraction lower where Fr > 5", "no case with Fr > 5" if hi.empty else "—", "not tested")

    for col, by, text in (("max_tension_N", "V", "maximum tension rises with the drag rate"),
                          ("max_tension_N", "K", "maximum tension rises with k")):
        frac, total = _trend(agg, col, by, increasing=True)
        add("4.3", text, f"{100 * frac:.0f} % of {total} pairs" if total else "—", _trend_verdict(frac, total))

    for v, largest, text in ((0.25, False, "max intruder force at 0.25 m/s is largest for k = 0.1 kN/m"),
                             (32, True, "max intruder force at 32 m/s is smallest for k = 0.1 kN/m")):
        sub = agg[agg["V"] == v]
        if len(sub) > 1 and (sub["K"] == 100).any():
            order = sub.sort_values("max_intruder_force_N")["K"].to_numpy()
            hit = order[0] == 100 if largest else order[-1] == 100
            add("4.3", text, ", ".join(f"{k / 1000:g}: {f:.3g} N" for k, f in
                                        zip(sub["K"], sub["max_intruder_force_N"])),
                "reproduced" if hit else "not reproduced")
        else:
            add("4.3", text, "—", "not tested")

    def k_spread(sub, col):
        s = sub.groupby("V")[col].agg(lambda w: (w.max() - w.min()) / w.mean())
        return float(s.mean()) if len(s) else np.nan
    if len(agg["K"].unique()) > 1:
        low, high = k_spread(agg[agg["V"] <= 1], "w_bulk_J"), k_spread(agg[agg["V"] >= 2], "w_bulk_J")
        ok = np.isfinite(low) and np.isfinite(high)
        add("4.4", "work on the assembly ≈ constant in k at <= 1 m/s, diverging at >= 2 m/s (relative spread across k)",
            f"{low:.2f} at <= 1 m/s, {high:.2f} at >= 2 m/s" if ok else "—",
            ("reproduced" if high > 2 * low and low < 0.3 else "partly" if high > low else "not reproduced") if ok else "not tested")

    for col, reading in (("w_bulk_fraction", "energy reading"), ("w_bulk_fraction_literal", "literal reading")):
        if agg.empty:
            continue
        mean, low, high = agg[col].mean(), agg[col].min(), agg[col].max()
        add("4.4, 5", f"normalised work ≈ 80 % on average ({reading}; rule: 70-90 %)", f"{100 * mean:.0f} %",
            "reproduced" if 0.7 <= mean <= 0.9 else "partly" if 0.6 <= mean <= 1.0 else "not reproduced")
        # a share of the work lies in [0, 1]; outside it the reading is not a share at all
        add("4.4, 5", f"normalised work >= 60 % everywhere ({reading}; rule: all within [0.6, 1])",
            f"{100 * low:.0f} % to {100 * high:.0f} %",
            "not reproduced" if high > 1.0 or low < 0.5 else "reproduced" if low >= 0.6 else "partly")
        for v, target, text in ((0.25, 1.0, "≈ 100 % at (0.25 m/s, 100 kN/m)"), (32, 0.6, "≈ 60 % at (32 m/s, 100 kN/m)")):
            c = _case(agg, 100000, v)
            add("4.4", f"normalised work {text} ({reading}; rule: within 0.1, partly 0.2)",
                _fmt(c, col, 100, "%") if c is not None else "—",
                ("reproduced" if abs(c[col] - target) <= 0.1 else "partly" if abs(c[col] - target) <= 0.2
                 else "not reproduced") if c is not None else "not tested")

    ss = agg[agg["stick_slip"] > 0.5]
    if not ss.empty:
        ratio = (ss["short_chains_slip"] / ss["short_chains_stick"]).replace([np.inf], np.nan).dropna()
        add("4.1", "short chains spike during slips (mean short-chain count in slip / in stick, stick-slip cases)",
            f"{ratio.mean():.2f} over {len(ratio)} cases" if len(ratio) else "—",
            ("reproduced" if ratio.mean() > 1.2 else "partly" if ratio.mean() > 1.0 else "not reproduced") if len(ratio) else "not tested")
    else:
        add("4.1", "short chains spike during slips", "no stick-slip case", "not tested")
    return pd.DataFrame(rows)


def to_markdown(table: pd.DataFrame) -> str:
    return markdown(table[["section", "claim", "ours", "verdict"]])
