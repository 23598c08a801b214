"""Load-cell recordings of one drag: reading, validation, drag-start detection, and the
recording as the diagnosis's first value (:func:`load` -> :class:`Recording`, the file read once).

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

Motion onset. With a ramp the tension-based start depends on the ramp's shape: a piston
whose velocity rises as a cosine loads the wire as t^3 at first, one accelerating uniformly
as t^2, and the line fitted to the rise meets the offset later after the gentler start.
:func:`motion_onset` finds when the tether itself began to move, from the tether channel,
by fitting x = a (t - t0)^p (p free in [1, 4]: a step start, a uniform acceleration, a
jerk-limited or cosine start) to the first few millimetres of its travel.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import median_abs_deviation

from ..schema import POSITIONS, SPIN, TENSION_TRACE

REQUIRED = TENSION_TRACE
OPTIONAL = POSITIONS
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
    if not path.is_file():
        raise RecordingError(
            f"{path}: is not a regular file (a device or a pipe, which may never end); "
            "give a CSV file"
        )
    try:  # pandas renames a repeated column (tension_N.1): read the header itself first
        with open(path, newline="", errors="replace") as f:
            header = next(csv.reader(f), [])
    except OSError as e:
        raise RecordingError(f"{path}: cannot be read ({e.strerror})") from None
    names = [h.strip() for h in header]
    repeated = sorted(
        {n for n in names if names.count(n) > 1 and n in REQUIRED + OPTIONAL + (SPIN,)}
    )
    if repeated:
        raise RecordingError(
            f"{path}: column(s) {', '.join(repeated)} appear more than once in the "
            "header; which one is meant? Keep one column of each name"
        )
    try:
        df = pd.read_csv(path)
    except Exception as e:  # pandas raises several kinds
        raise RecordingError(f"{path}: not a readable CSV file ({e})") from None
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise RecordingError(
            f"{path}: missing column(s) {', '.join(missing)}; "
            f"required: {', '.join(REQUIRED)}; found: {', '.join(df.columns)}"
        )
    half = [c for c in OPTIONAL if c in df.columns]
    if len(half) == 1:
        other = next(c for c in OPTIONAL if c not in half)
        raise RecordingError(
            f"{path}: it has {half[0]} but no {other}; the positions are read as a "
            f"pair: add {other}, or remove {half[0]} to use the load cell alone"
        )
    cols = [c for c in REQUIRED + OPTIONAL + (SPIN,) if c in df.columns]
    df = df[cols]
    if len(df) == 0:
        raise RecordingError(
            f"{path}: no samples (a header only); at least {MIN_SAMPLES} are needed"
        )
    for c in cols:
        if not pd.api.types.is_numeric_dtype(df[c]):
            raise RecordingError(f"{path}: column {c} is not numeric")
        bad = df[c].isna() | ~np.isfinite(df[c].to_numpy(dtype=float))
        if bad.any():
            raise RecordingError(
                f"{path}: column {c} has {int(bad.sum())} missing or non-finite "
                f"value(s), first at row {int(np.flatnonzero(bad)[0]) + 2}"
            )
    if len(df) < MIN_SAMPLES:
        raise RecordingError(f"{path}: {len(df)} samples; at least {MIN_SAMPLES} are needed")
    t = df["time_s"].to_numpy()
    steps = np.diff(t)
    if (steps <= 0).any():
        row = int(np.flatnonzero(steps <= 0)[0]) + 3
        raise RecordingError(f"{path}: time_s does not increase (row {row})")
    rate = 1.0 / float(np.median(steps))
    if rate < MIN_RATE_HZ:
        raise RecordingError(
            f"{path}: sampled at {rate:.0f} Hz; at least {MIN_RATE_HZ:.0f} Hz are needed"
        )
    gaps = np.flatnonzero(steps > MAX_GAP_STEPS * float(np.median(steps)))
    if len(gaps):
        i = int(gaps[0])
        raise RecordingError(
            f"{path}: a gap of {steps[i]:.4g} s in time_s at row {i + 3} "
            f"({t[i]:.6g} s -> {t[i + 1]:.6g} s, {len(gaps)} gap(s) in all) where samples "
            f"come every {1 / rate:.3g} s; the recording must be continuous (cut it "
            "at the gap)"
        )
    # a drag before its scale: a recording of noise alone is not one in other units
    try:
        detect_start(t, df["tension_N"].to_numpy(float))
    except RecordingError as e:
        raise RecordingError(f"{path}: {e}") from None
    if expected_tension_N:
        peak = float(np.percentile(np.abs(df["tension_N"]), 99))
        ratio = peak / expected_tension_N
        if ratio > 100 or ratio < 0.01:
            hint = "kN or another unit" if ratio < 0.01 else "mN or another unit"
            raise RecordingError(
                f"{path}: tension_N peaks at {peak:.3g}, {ratio:.3g} times the {expected_tension_N:.3g} N "
                f"the setup gives; is it in {hint}? tension_N must be in newtons"
            )
    return df.reset_index(drop=True)


def detect_start(
    t: np.ndarray,
    tension: np.ndarray,
    quiet: float = 0.02,
    threshold: float = 6.0,
    hold: float = 0.005,
) -> float:
    """The time the drag starts (see the module docstring)."""
    t = np.asarray(t, float)
    f = np.asarray(tension, float)
    q = t <= t[0] + quiet
    if q.sum() < 10:
        raise RecordingError(
            "the recording has too few samples before the drag to measure the noise"
        )
    offset = float(np.median(f[q]))
    sigma = float(median_abs_deviation(f[q], scale="normal")) or 1e-12  # about the median, `offset`
    above = f > offset + threshold * sigma
    n_hold = max(1, int(round(hold / np.median(np.diff(t)))))
    run = np.convolve(above.astype(int), np.ones(n_hold, int), mode="valid")
    first = np.flatnonzero(run == n_hold)
    if len(first) == 0:
        raise RecordingError(
            "no drag found: the tension never rises above the noise of the first samples"
        )
    i0 = int(first[0])
    # the rise from i0 to where it first reaches half of its first peak
    j = i0
    while j + 1 < len(f) and f[j + 1] >= f[j] - 2 * sigma:
        j += 1
    half = offset + 0.5 * (f[j] - offset)
    k = i0 + int(np.argmax(f[i0 : j + 1] >= half)) if f[j] > offset else i0
    if k - i0 >= 2:
        slope, intercept = np.polyfit(t[i0 : k + 1], f[i0 : k + 1], 1)
        if slope > 0:
            return float((offset - intercept) / slope)
    return float(t[i0])


ONSET_POWERS = (1.0, 4.0)  # the range of p in x = a (t - t0)^p
ONSET_SPAN = 20.0  # the fitted travel: up to this many times the detection threshold
ONSET_DRAWS = 40  # the parametric bootstrap of the onset's sd (onset_sd)


def _power_fit(
    t: np.ndarray, y: np.ndarray, t0s: np.ndarray, ps: np.ndarray
) -> tuple[float, float, float]:
    """The (t0, p) of the grid that fits y = a max(t - t0, 0)^p best in least squares (a
    profiled out, >= 0); returns (t0, p, sse)."""
    dt = np.maximum(t[None, None, :] - t0s[None, :, None], 0.0)
    B = dt ** ps[:, None, None]
    bb = np.einsum("pki,pki->pk", B, B)
    by = np.einsum("pki,i->pk", B, y)
    sse = float(y @ y) - np.where(bb > 0, np.maximum(by, 0.0) ** 2 / np.where(bb > 0, bb, 1.0), 0.0)
    i, k = np.unravel_index(int(np.argmin(sse)), sse.shape)
    return float(t0s[k]), float(ps[i]), float(sse[i, k])


def motion_onset(
    t: np.ndarray, x: np.ndarray, quiet: float = 0.02, threshold: float = 6.0, hold: float = 0.005
) -> float:
    """When a position channel (the tether's) began to move, in the recording's time.

    The zero and noise sd come from the median and the MAD of the first `quiet` seconds (the
    sd where the MAD is 0: an encoder quantised more coarsely than its noise); the motion is
    detected where the travel stays above `threshold` sd for `hold` seconds; then
    x = a (t - t0)^p is fitted, by least squares with a profiled out, to the samples from as
    long before that crossing as after it up to where the travel reaches ONSET_SPAN times the
    threshold (and at least 6 samples past the crossing). The power covers every start that
    begins at rest: p = 1 a step in velocity, 2 a uniform acceleration, 3 a velocity rising as
    a cosine (or any start whose acceleration rises linearly from 0). For a velocity profile
    that is point-symmetric about the middle of its ramp (uniform or cosine, of any duration
    t_r) the tether is then t_r / 2 behind V (t - t0) once at speed, whatever the shape.
    Raises RecordingError if the channel never moves above its noise.
    """
    return onset_fit(t, x, quiet, threshold, hold)["t0"]


def _amplitude(t: np.ndarray, y: np.ndarray, t0: float, p: float) -> float:
    b = np.maximum(t - t0, 0.0) ** p
    bb = float(b @ b)
    return max(float(b @ y), 0.0) / bb if bb > 0 else 0.0


def onset_fit(
    t: np.ndarray, x: np.ndarray, quiet: float = 0.02, threshold: float = 6.0, hold: float = 0.005
) -> dict:
    """The fit behind :func:`motion_onset`: t0, p, a (of x - zero = a (t - t0)^p), the
    channel's noise sd and the fitted window (t from, t to)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    q = t <= t[0] + quiet
    if q.sum() < 10:
        raise RecordingError(
            "the recording has too few samples before the drag to measure the "
            "position channel's noise"
        )
    y = x - float(np.median(x[q]))
    # a coarsely quantised encoder can read one value on more than half of the quiet samples
    # (MAD 0): its sd then stands for the noise
    sigma = float(median_abs_deviation(x[q], scale="normal")) or float(np.std(x[q])) or 1e-9
    thr = threshold * sigma
    step = float(np.median(np.diff(t)))
    n_hold = max(1, int(round(hold / step)))
    run = np.convolve((y > thr).astype(int), np.ones(n_hold, int), mode="valid")
    first = np.flatnonzero(run == n_hold)
    if len(first) == 0:
        raise RecordingError("the tether channel never moves above the noise of its first samples")
    ic = int(first[0])
    reach = np.flatnonzero(y[ic:] >= ONSET_SPAN * thr)
    ie = ic + max(6, int(reach[0]) if len(reach) else 6)
    ie = min(ie, len(y) - 1)
    i0 = max(0, ic - (ie - ic))
    tw, yw = t[i0 : ie + 1], y[i0 : ie + 1]
    # a coarse grid of (t0, p), then a fine one round its best point
    # t0 may lie anywhere in the window: a crossing made early by the noise does not force it
    t0s = np.linspace(tw[0], tw[-1], ie - i0 + 1)
    ps = np.linspace(*ONSET_POWERS, 31)
    t0, p, _ = _power_fit(tw, yw, t0s, ps)
    dt0, dp = (t0s[1] - t0s[0]) if len(t0s) > 1 else step, ps[1] - ps[0]
    t0s = np.linspace(max(tw[0], t0 - dt0), min(tw[-1], t0 + dt0), 41)
    ps = np.linspace(max(ONSET_POWERS[0], p - dp), min(ONSET_POWERS[1], p + dp), 21)
    t0, p, _ = _power_fit(tw, yw, t0s, ps)
    a = _amplitude(tw, yw, t0, p)
    return {"t0": t0, "p": p, "a": a, "sigma": sigma, "window": (float(tw[0]), float(tw[-1]))}


def onset_sd(
    t: np.ndarray,
    x: np.ndarray,
    draws: int = ONSET_DRAWS,
    seed: int = 20261224,
    quiet: float = 0.02,
    threshold: float = 6.0,
    hold: float = 0.005,
    fit: dict | None = None,
) -> float:
    """The sd of :func:`motion_onset` on this channel, by a parametric bootstrap: the fitted
    start a (t - t0)^p, with the channel's own noise sd added afresh, is fitted again `draws`
    times over the recording's own samples, quiet part and window included (the detection,
    the window and the grid act as on the recording). Returns the sd (ddof 1) of the refitted
    onsets. It is the recording's measurement error of the onset, which the model's
    ensemble does not carry when the recording's start is gentler than the model's (a cosine
    start of 0.28 s through a 20 um encoder: about 2.6 ms, against at most 0.9 ms for a
    uniform start). `fit`: :func:`onset_fit` of this channel, when already made."""
    t = np.asarray(t, float)
    fit = fit or onset_fit(t, x, quiet, threshold, hold)
    t0, p, a, sigma = fit["t0"], fit["p"], fit["a"], fit["sigma"]
    # the samples the fit can reach: the quiet part, up to well past the fitted window
    span = fit["window"][1] - fit["window"][0]
    keep = t <= fit["window"][1] + max(span, 20 * hold)
    tk = t[keep]
    clean = a * np.maximum(tk - t0, 0.0) ** p
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(draws):
        try:
            out.append(
                motion_onset(tk, clean + rng.normal(0.0, sigma, len(tk)), quiet, threshold, hold)
            )
        except RecordingError:  # a draw whose noise hides the start: it does not count
            continue
    return float(np.std(out, ddof=1)) if len(out) > 2 else float("nan")


# ------------------------------------------------------------------- the recording read


@dataclass(frozen=True)
class Trace:
    """A trace from its drag start: t [s], tension [N] zeroed, positions [m] and spin [rad/s]
    (or None) relative to their values before the start; `onset` [s] when the tether began to
    move, from the tether channel (:func:`motion_onset`), on the same clock (negative: before
    the tension-based start; 0 when not measured)."""

    t: np.ndarray
    f: np.ndarray
    tether: np.ndarray | None = None
    intruder: np.ndarray | None = None
    spin: np.ndarray | None = None
    onset: float = 0.0

    def cut(self, t_end: float) -> "Trace":
        k = self.t <= t_end
        return Trace(
            self.t[k],
            self.f[k],
            *(None if x is None else x[k] for x in (self.tether, self.intruder, self.spin)),
            onset=self.onset,
        )

    @property
    def has_positions(self) -> bool:
        return self.tether is not None and self.intruder is not None

    @property
    def has_spin(self) -> bool:
        return self.spin is not None


@dataclass(frozen=True)
class Recording:
    """A recording read, validated and aligned (:func:`load`): its trace from the drag start
    (zeroed tension, positions and spin referred to their values before the start), and what
    the samples before the start measure.

    `start` [s] the drag start in the file's time; `zero` [N] and `noise` [N] the load cell's
    offset and noise sd (median and normal-consistent MAD before the start); `rate` [Hz];
    `position_noise` {channel: sd [m]} and `spin_noise` [rad/s] each channel's own noise
    before the start (empty / None without the channel); `onset` [s] the tether's motion
    onset after the start (:func:`motion_onset`; 0 without positions) and `onset_error` the
    message when the tether channel cannot give it (the positions are then refused when
    used); `feature_error` {feature: sd} the recording's own measurement sd of a feature
    where the model's ensemble does not carry it (the tether's lag, :func:`onset_sd`)."""

    path: Path
    trace: Trace
    start: float
    zero: float
    noise: float
    rate: float
    position_noise: dict = field(default_factory=dict)
    spin_noise: float | None = None
    onset: float = 0.0
    onset_error: str | None = None
    feature_error: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        return self.trace.t

    @property
    def f(self) -> np.ndarray:
        return self.trace.f

    @property
    def has_positions(self) -> bool:
        return self.trace.has_positions

    @property
    def has_spin(self) -> bool:
        return self.trace.has_spin


def load(path: str | Path, expected_peak: float | None = None) -> Recording:
    """The recording at `path` read once (:func:`read_recording`, refusing what is not a
    recording with a :class:`RecordingError`), its drag start found (:func:`detect_start`),
    the load cell's zero and noise taken from the samples before it, the optional channels
    referred to their values there."""
    path = Path(path)
    df = read_recording(path, expected_peak)
    t = df["time_s"].to_numpy(float)
    f = df["tension_N"].to_numpy(float)
    start = detect_start(t, f)
    before = t < start
    if before.sum() < 10:
        raise RecordingError(
            f"{path}: fewer than 10 samples before the drag start at "
            f"{start:.4f} s; the noise and zero cannot be measured"
        )
    zero = float(np.median(f[before]))
    # the normal-consistent MAD, about the median (the zero)
    noise = float(median_abs_deviation(f[before], scale="normal"))
    rate = 1.0 / float(np.median(np.diff(t)))
    keep = t >= start
    pos = {}
    # each encoder's own noise, so that the model's positions get it channel by channel
    # (one level for both, the larger, put the rig's 0.15-0.45 mm intruder noise on the
    # model's tether too, whose encoder reads 0.015 mm)
    position_noise = {}
    onset, onset_error = 0.0, None
    feature_error: dict[str, float] = {}
    if all(c in df.columns for c in OPTIONAL):
        for c in OPTIONAL:
            x = df[c].to_numpy(float)
            x0 = float(np.median(x[before]))
            pos[c] = x[keep] - x0
            position_noise[c] = float(median_abs_deviation(x[before], scale="normal"))
        try:  # refused only if the positions are used (the diagnosis), not by --no-positions
            xt = df["tether_x_m"].to_numpy(float)
            fit = onset_fit(t, xt)
            onset = fit["t0"] - start
            feature_error["tether_lag"] = onset_sd(t, xt, fit=fit)
        except RecordingError as e:
            onset_error = f"{path}: {e}; without it the positions cannot be used (--no-positions)"
    # the spin channel, zeroed as the load cell is (a gyroscope's bias)
    spin_noise = None
    spin = None
    if SPIN in df.columns:
        w = df[SPIN].to_numpy(float)
        spin = w[keep] - float(np.median(w[before]))
        spin_noise = float(median_abs_deviation(w[before], scale="normal"))
    trace = Trace(
        t[keep] - start, f[keep] - zero, pos.get("tether_x_m"), pos.get("intruder_x_m"), spin, onset
    )
    return Recording(
        path,
        trace,
        start,
        zero,
        noise,
        rate,
        position_noise,
        spin_noise,
        onset,
        onset_error,
        feature_error,
    )


def channels(
    recording: Recording, use_positions: bool = True, use_spin: bool = True
) -> tuple[bool, bool]:
    """The optional channels a diagnosis compares: (positions, spin), each when asked for and
    recorded. Raises :class:`RecordingError` when the positions would be used but the tether
    channel gives no motion onset (the message names the way out, ``--no-positions``)."""
    positions = bool(use_positions and recording.has_positions)
    if positions and recording.onset_error:
        raise RecordingError(recording.onset_error)
    return positions, bool(use_spin and recording.has_spin)
