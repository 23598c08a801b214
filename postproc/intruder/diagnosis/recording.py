"""Load-cell recordings of one drag: reading, validation, drag-start detection.

A recording is a CSV with columns ``time_s, tension_N``, optionally
``tether_x_m, intruder_x_m`` (both or neither) and ``intruder_wy_rad_s`` (the
intruder's spin about y, e.g. a gyroscope in it; its zero taken from the idle
samples), sampled at >= 200 Hz, with noise and an unknown delay before the drag
starts. :func:`read_recording` refuses anything that is
not such a recording with a :class:`RecordingError` whose message says what is
wrong (the CLI turns it into exit status 2).

Drag start. Before the piston moves the load cell reads its offset plus noise;
once the tether moves the tension rises, at first at the rate K V of the stick
phase. :func:`detect_start` takes the offset and noise level from the median and
the median absolute deviation of the first `quiet` seconds, finds the first
sample that stays above offset + `threshold` sigma for `hold` seconds, fits a
line to the rise from there to half its first peak and returns where that
line meets the offset: the start is placed within a fraction of a sample of
where the loading began, not where the noise was first exceeded.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import median_abs_deviation

REQUIRED = ("time_s", "tension_N")
OPTIONAL = ("tether_x_m", "intruder_x_m")
SPIN = "intruder_wy_rad_s"
MIN_RATE_HZ = 200.0
MIN_SAMPLES = 100
MAX_GAP_STEPS = 5.0  # a step longer than this many median steps is a gap in the recording


class RecordingError(ValueError):
    """The file is not a usable recording; the message says why."""


def read_recording(path: str | Path, expected_tension_N: float | None = None) -> pd.DataFrame:
    """The recording as a DataFrame, validated.

    `expected_tension_N`, when given (e.g. the median peak tension of the
    baseline simulations), is the scale the tension must be near: a recording
    whose peak is more than 100 times smaller or larger is refused as being in
    other units (kN, or mN, where N are expected).
    """
    path = Path(path)
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    if path.is_dir():
        raise RecordingError(f"{path}: is a folder, not a CSV file")
    try:  # pandas renames a repeated column (tension_N.1): read the header itself first
        with open(path, newline="", errors="replace") as f:
            header = next(csv.reader(f), [])
    except OSError as e:
        raise RecordingError(f"{path}: cannot be read ({e.strerror})") from None
    names = [h.strip() for h in header]
    repeated = sorted({n for n in names if names.count(n) > 1 and n in REQUIRED + OPTIONAL + (SPIN,)})
    if repeated:
        raise RecordingError(f"{path}: column(s) {', '.join(repeated)} appear more than once in the "
                             "header; which one is meant? Keep one column of each name")
    try:
        df = pd.read_csv(path)
    except Exception as e:  # pandas raises several kinds
        raise RecordingError(f"{path}: not a readable CSV file ({e})") from None
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise RecordingError(f"{path}: missing column(s) {', '.join(missing)}; "
                             f"required: {', '.join(REQUIRED)}; found: {', '.join(df.columns)}")
    cols = [c for c in REQUIRED + OPTIONAL + (SPIN,) if c in df.columns]
    df = df[cols]
    if len(df) == 0:
        raise RecordingError(f"{path}: no samples (a header only); at least {MIN_SAMPLES} are needed")
    for c in cols:
        if not pd.api.types.is_numeric_dtype(df[c]):
            raise RecordingError(f"{path}: column {c} is not numeric")
        bad = df[c].isna() | ~np.isfinite(df[c].to_numpy(dtype=float))
        if bad.any():
            raise RecordingError(f"{path}: column {c} has {int(bad.sum())} missing or non-finite "
                                 f"value(s), first at row {int(np.flatnonzero(bad)[0]) + 2}")
    if len(df) < MIN_SAMPLES:
        raise RecordingError(f"{path}: {len(df)} samples; at least {MIN_SAMPLES} are needed")
    t = df["time_s"].to_numpy()
    steps = np.diff(t)
    if (steps <= 0).any():
        row = int(np.flatnonzero(steps <= 0)[0]) + 3
        raise RecordingError(f"{path}: time_s does not increase (row {row})")
    rate = 1.0 / float(np.median(steps))
    if rate < MIN_RATE_HZ:
        raise RecordingError(f"{path}: sampled at {rate:.0f} Hz; at least {MIN_RATE_HZ:.0f} Hz are needed")
    gaps = np.flatnonzero(steps > MAX_GAP_STEPS * float(np.median(steps)))
    if len(gaps):
        i = int(gaps[0])
        raise RecordingError(f"{path}: a gap of {steps[i]:.4g} s in time_s at row {i + 3} "
                             f"({t[i]:.6g} s -> {t[i + 1]:.6g} s, {len(gaps)} gap(s) in all) where samples "
                             f"come every {1 / rate:.3g} s; the recording must be continuous (cut it "
                             "at the gap)")
    if expected_tension_N:
        peak = float(np.percentile(np.abs(df["tension_N"]), 99))
        ratio = peak / expected_tension_N
        if ratio > 100 or ratio < 0.01:
            hint = "kN or another unit" if ratio < 0.01 else "mN or another unit"
            raise RecordingError(
                f"{path}: tension_N peaks at {peak:.3g}, {ratio:.3g} times the {expected_tension_N:.3g} N "
                f"the setup gives; is it in {hint}? tension_N must be in newtons")
    return df.reset_index(drop=True)


def detect_start(t: np.ndarray, tension: np.ndarray, quiet: float = 0.02, threshold: float = 6.0,
                 hold: float = 0.005) -> float:
    """The time the drag starts (see the module docstring)."""
    t = np.asarray(t, float)
    f = np.asarray(tension, float)
    q = t <= t[0] + quiet
    if q.sum() < 10:
        raise RecordingError("the recording has too few samples before the drag to measure the noise")
    offset = float(np.median(f[q]))
    sigma = float(median_abs_deviation(f[q], scale="normal")) or 1e-12  # about the median, `offset`
    above = f > offset + threshold * sigma
    n_hold = max(1, int(round(hold / np.median(np.diff(t)))))
    run = np.convolve(above.astype(int), np.ones(n_hold, int), mode="valid")
    first = np.flatnonzero(run == n_hold)
    if len(first) == 0:
        raise RecordingError("no drag found: the tension never rises above the noise of the first samples")
    i0 = int(first[0])
    # the rise from i0 to where it first reaches half of its first peak
    j = i0
    while j + 1 < len(f) and f[j + 1] >= f[j] - 2 * sigma:
        j += 1
    half = offset + 0.5 * (f[j] - offset)
    k = i0 + int(np.argmax(f[i0:j + 1] >= half)) if f[j] > offset else i0
    if k - i0 >= 2:
        slope, intercept = np.polyfit(t[i0:k + 1], f[i0:k + 1], 1)
        if slope > 0:
            return float((offset - intercept) / slope)
    return float(t[i0])
