"""The signature of a tension trace: statistics that physics moves.

Stick-slip traces cannot be compared point by point once their events fall out
of phase, so a recording and simulations are compared through these numbers
and the spread of the simulated ones over packings (:func:`zscores`).

Features of T(t), t measured from the drag start (see recording.detect_start):

- level: mean, 10/50/90/99th percentiles of T;
- slips: a drop is a fall of T from a local maximum by at least `drop_min`
  (default 5 % of the 99th percentile); drop count per second, mean, median
  and 90th percentile of the drop sizes; waiting time between drops (mean,
  median); the loading slope = median over stick phases of the least-squares
  slope dT/dt from the trough after one drop to the peak before the next;
- first peak: height and time of the first drop's peak;
- trend: slope of the drop peaks' heights against time, relative to their mean
  (the paper sees the peaks decay along the box);
- spectrum: shares of the detrended trace's power in 0-10, 10-50, 50-200 Hz.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

FEATURES = [
    "mean", "p10", "p50", "p90", "p99", "drop_rate_hz", "drop_mean", "drop_median", "drop_p90",
    "wait_mean", "wait_median", "loading_slope", "first_peak", "first_peak_time", "peak_trend",
    "power_0_10", "power_10_50", "power_50_200",
]


def find_drops(t: np.ndarray, f: np.ndarray, drop_min: float) -> list[tuple[int, int]]:
    """(peak index, trough index) of every fall of at least drop_min from a running maximum."""
    drops = []
    i, n = 0, len(f)
    while i < n - 1:
        peak = i
        while i + 1 < n and f[i + 1] >= f[peak]:
            i += 1
            peak = i
        trough = peak
        while i + 1 < n and f[i + 1] < f[peak]:
            i += 1
            if f[i] < f[trough]:
                trough = i
            if f[i] > f[trough] + drop_min:  # it rises again: the fall has ended
                break
        if f[peak] - f[trough] >= drop_min:
            drops.append((peak, trough))
        i = max(i, trough)
        if i == peak:
            i += 1
    return drops


def signature(t: np.ndarray, f: np.ndarray, drop_min: float | None = None) -> dict:
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    p99 = float(np.percentile(f, 99))
    drop_min = 0.05 * abs(p99) if drop_min is None else drop_min
    duration = t[-1] - t[0]
    drops = find_drops(t, f, drop_min)
    sizes = np.array([f[p] - f[q] for p, q in drops])
    peaks_t = np.array([t[p] for p, _ in drops])
    peaks_f = np.array([f[p] for p, _ in drops])
    waits = np.diff(peaks_t)
    slopes = []
    for (_, q), (p_next, _) in zip(drops[:-1], drops[1:]):
        if p_next - q >= 3:
            slopes.append(np.polyfit(t[q:p_next + 1], f[q:p_next + 1], 1)[0])
    out = {
        "mean": float(f.mean()), "p10": float(np.percentile(f, 10)), "p50": float(np.percentile(f, 50)),
        "p90": float(np.percentile(f, 90)), "p99": p99,
        "drop_rate_hz": len(drops) / duration if duration > 0 else np.nan,
        "drop_mean": float(sizes.mean()) if len(sizes) else 0.0,
        "drop_median": float(np.median(sizes)) if len(sizes) else 0.0,
        "drop_p90": float(np.percentile(sizes, 90)) if len(sizes) else 0.0,
        "wait_mean": float(waits.mean()) if len(waits) else np.nan,
        "wait_median": float(np.median(waits)) if len(waits) else np.nan,
        "loading_slope": float(np.median(slopes)) if slopes else np.nan,
        "first_peak": float(peaks_f[0]) if len(drops) else np.nan,
        "first_peak_time": float(peaks_t[0] - t[0]) if len(drops) else np.nan,
        "peak_trend": (float(np.polyfit(peaks_t, peaks_f, 1)[0] / peaks_f.mean())
                       if len(drops) >= 3 and peaks_f.mean() != 0 else np.nan),
    }
    dt = float(np.median(np.diff(t)))
    detrended = f - np.polyval(np.polyfit(t, f, 1), t)
    power = np.abs(np.fft.rfft(detrended)) ** 2
    freq = np.fft.rfftfreq(len(f), dt)
    total = power[1:].sum() or 1.0
    for lo, hi in ((0, 10), (10, 50), (50, 200)):
        band = (freq > lo) & (freq <= hi)
        out[f"power_{lo}_{hi}"] = float(power[band].sum() / total)
    return out


def zscores(recording: dict, ensemble: pd.DataFrame) -> pd.Series:
    """(recording - ensemble mean) / ensemble sd per feature; NaN where the ensemble has no spread."""
    mean = ensemble[FEATURES].mean()
    sd = ensemble[FEATURES].std(ddof=1).replace(0, np.nan)
    return (pd.Series(recording)[FEATURES] - mean) / sd
