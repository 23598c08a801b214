"""The signature of a tension trace: statistics that physics moves.

Stick-slip traces cannot be compared point by point once their events fall out
of phase, so a recording and simulations are compared through these numbers
(:mod:`intruder.diagnosis.features` adds the measuring chain's own and names the
compared list).

Features of T(t), t measured from the drag start (see recording.detect_start):

- level: mean, 10/50/90/99th percentiles of T;
- slips (:func:`find_drops`): a drop is a fall of T from a local maximum by at
  least `drop_min` (default 5 % of the 99th percentile); drop count per second,
  mean, median and 90th percentile of the drop sizes; waiting time between drops
  (mean, median); the loading slope = median over stick phases of the
  least-squares slope dT/dt from the trough after one drop to the peak before the
  next;
- first peak: height and time of the first drop's peak;
- trend: slope of the drop peaks' heights against time, relative to their mean
  (the paper sees the peaks decay along the box);
- spectrum: shares of the linearly detrended trace's power (``scipy.signal.periodogram``,
  the DC bin excluded from the total) in the bands 0-10, 10-50, 50-100, 100-200 and 200-500 Hz
  (a band wholly above the Nyquist frequency: NaN). A load cell's low-pass takes the power of
  the upper bands, in proportion to its response there; a gain leaves the shares alone.
"""
from __future__ import annotations

import numpy as np
from scipy import signal as sps

BANDS_HZ = ((0, 10), (10, 50), (50, 100), (100, 200), (200, 500))


def find_drops(t: np.ndarray, f: np.ndarray, drop_min: float) -> list[tuple[int, int]]:
    """(peak index, trough index) of every fall of at least `drop_min` from a local maximum.

    A peak is a local maximum (the last sample of a flat top) that the trace reached by a
    rise of more than `drop_min` from the lowest point since the nearest higher sample
    before it (or that is the highest so far), and that it then leaves by a fall of at least
    `drop_min` before regaining its height; the trough is the lowest sample (the first of
    equals) between it and the next peak, or the end of the trace. Peaks and their left bases
    come from ``scipy.signal.find_peaks`` with ``prominence=drop_min`` on the trace padded
    with a sample far below its start (so the first sample, or a new highest value, needs no
    rise before it) and one far above its end (so the last sample can be a trough). Small
    wiggles (of less than `drop_min`) inside a fall are part of it. `t` is unused (kept for
    the interface)."""
    f = np.asarray(f, float)
    if len(f) == 0:
        return []
    pad = float(np.ptp(f)) + abs(drop_min) + 1.0
    padded = np.concatenate([[f.min() - pad], f, [f.max() + pad]])
    _, props = sps.find_peaks(padded, prominence=drop_min, plateau_size=1)
    # find_peaks' prominence takes the smaller of the two sides at >= drop_min; the rise into
    # a peak must exceed drop_min (a rebound of exactly drop_min stays inside the fall)
    risen = padded[props["left_edges"]] > padded[props["left_bases"]] + drop_min
    peaks = props["right_edges"][risen] - 1
    ends = np.append(peaks[1:], len(f))
    drops = []
    for p, e in zip(peaks, ends):
        q = int(p + np.argmin(f[p:e]))
        if f[p] - f[q] >= drop_min:  # two equal peaks with a shallow dip: only the later one
            drops.append((int(p), q))
    return drops


def signature(t: np.ndarray, f: np.ndarray, drop_min: float | None = None) -> dict:
    """The features of the module docstring for T = `f` sampled (uniformly) at times `t`."""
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
            slopes.append(np.polyfit(t[q : p_next + 1], f[q : p_next + 1], 1)[0])
    out = {
        "mean": float(f.mean()),
        "p10": float(np.percentile(f, 10)),
        "p50": float(np.percentile(f, 50)),
        "p90": float(np.percentile(f, 90)),
        "p99": p99,
        "drop_rate_hz": len(drops) / duration if duration > 0 else np.nan,
        "drop_mean": float(sizes.mean()) if len(sizes) else 0.0,
        "drop_median": float(np.median(sizes)) if len(sizes) else 0.0,
        "drop_p90": float(np.percentile(sizes, 90)) if len(sizes) else 0.0,
        "wait_mean": float(waits.mean()) if len(waits) else np.nan,
        "wait_median": float(np.median(waits)) if len(waits) else np.nan,
        "loading_slope": float(np.median(slopes)) if slopes else np.nan,
        "first_peak": float(peaks_f[0]) if len(drops) else np.nan,
        "first_peak_time": float(peaks_t[0] - t[0]) if len(drops) else np.nan,
        "peak_trend": (
            float(np.polyfit(peaks_t, peaks_f, 1)[0] / peaks_f.mean())
            if len(drops) >= 3 and peaks_f.mean() != 0
            else np.nan
        ),
    }
    fs = 1.0 / float(np.median(np.diff(t)))
    freq, power = sps.periodogram(f, fs=fs, window="boxcar", detrend="linear", scaling="spectrum")
    total = power[1:].sum() or 1.0
    for lo, hi in BANDS_HZ:
        band = (freq > lo) & (freq <= hi)
        # a band above the Nyquist frequency holds nothing of the trace: no feature
        out[f"power_{lo}_{hi}"] = float(power[band].sum() / total) if band.any() else np.nan
    return out
