"""The diagnosis's features: the signature of a trace, and the statistics that measure the
measuring chain rather than the bed.

Trace statistics (:mod:`intruder.diagnosis.signature`): levels, force drops, waiting times,
spectrum, first peak, windows along the drag. Stick-slip traces cannot be compared point by
point once their events fall out of phase, so recordings and simulations are compared through
these numbers.

Physics of the measuring chain. During a stick the intruder barely moves and the tension
rises at K_app V, where 1/K_app = 1/K_eff + 1/K_bed: the wire-and-load-cell chain (K_eff)
in series with the bed's own compliance around the intruder. So:

- ``stick_stiffness`` [N/m]: the median over loading segments (trough after one drop to the
  peak before the next) of a Theil-Sen (robust) slope dT/dt, divided by V;
- ``drop_fall_rate`` [1/s]: how fast the drops fall per newton of drop, the steepest fall
  between two samples of a drop over its size (median over the drops). A gain (pulley friction)
  leaves it alone; a low-pass caps it at about its own rate; a softer chain, the intruder
  slipping on a spring of longer period, lowers it a little (measured on the model's 0.6 m
  box, 1 kHz: a 40 Hz 2nd-order low-pass lowers it by 3.9 scatter units, K/K_chain = 1.5 by 0.8);
- ``stiffness_over_level`` [1/m]: stick_stiffness over the median drop-peak height. A uniform
  gain of the tension (pulley friction, a calibration factor) multiplies both and leaves
  the ratio alone; a softer chain lowers the slope at the same force level; a stronger bed
  raises the level at the same slope;
- ``first_rise_stiffness`` [N/m] and ``first_rise_exponent``: the first loading, between 10 %
  and 60 % of the first peak: its Theil-Sen slope / V, and the exponent p of T ~ t^p (a
  tether that starts at once loads linearly, p ~ 1; a piston accelerating uniformly over
  t_r loads as V t^2 / 2 t_r, p ~ 2 while t < t_r);
- ``buried_time`` [s]: how long the intruder stays in the bed. Under the calibration box's
  0.13 m of cover a horizontal pull lets the intruder rise; in some packings it surfaces
  within a third of the box, in others it stays to the end. Once it has surfaced the trace
  is the free oscillation of the intruder on its spring, not the bed's resistance, and the
  ensemble's late statistics split into two groups. So every other statistic is taken over
  the buried part of its own trace (the windows are quarters of that part), and the time
  itself is one feature: the last time the 50 ms running mean of T exceeds 15 % of the
  trace's 90th percentile (a rule the same for recording and model, gain-free);
- with position channels (``tether_x_m``, ``intruder_x_m``): ``k_direct`` [N/m], the
  chain's stiffness measured directly, whatever the bed does: the inverse of the Theil-Sen
  slope of the extension (tether - intruder) against T. The extension is the noisy variable
  (the encoders' noise, ~0.3 mm on the independent rig's intruder channel, against extensions
  of a few mm; the load cell's 0.3 N against tensions of tens of N), so it is the response:
  noise in the regressor attenuates a slope (T against the extension read 16-17 kN/m for a
  20 kN/m spring on the model's drags seen with the rig's noise, 18.1-18.9 on the rig's own
  effect-free recordings; this estimator reads 19.4-21.2 and 19.6-20.3); and
  ``tether_lag`` [s], how far the tether is behind V (t - t0) late in the drag, t0 its
  motion onset read off the tether channel itself
  (:func:`intruder.diagnosis.recording.motion_onset`). A ramp of t_r whose velocity profile is
  point-symmetric about its middle (a uniform acceleration, a cosine start) leaves it t_r / 2
  behind, whatever its shape. Measured from the tension-based drag start instead, the lag
  also holds the start detection's delay, which depends on the ramp's shape (a line fitted
  to a t^3 rise meets the offset later than one fitted to a t^2 rise) and on the bed: the
  independent rig's cosine start of 0.283 s was fitted as a uniform one of 0.239 s.
- with the spin channel (``intruder_wy_rad_s``, a gyroscope in the intruder, or a marked
  intruder on video): ``spin_mean`` and ``spin_abs_mean`` [rad/s], the mean of omega_y and of
  |omega_y| from the first slip (the first drop's peak) to the end of the buried part. They
  tell apart two effects that both make the bed stronger and that the tension and the
  positions confuse: a rolling resistance is a torque against each contact's relative
  rotation and lowers the intruder's spin, a higher sliding friction passes more tangential
  force, and torque, to it and raises it (benchmarks/spin_probe.py on the model's drags: 0.27 m/s
  of omega R apart against a spread of 0.05-0.10 m/s between packings).
"""
from __future__ import annotations

import numpy as np
from scipy import stats

from .recording import Trace
from .signature import BANDS_HZ, find_drops, signature

N_WINDOWS = 4
BASE_FEATURES = [
    "mean",
    "p10",
    "p50",
    "p90",
    "p99",
    "drop_rate_hz",
    "drop_mean",
    "drop_median",
    "drop_p90",
    "wait_median",
    "loading_slope",
    "first_peak",
    "first_peak_time",
    "peak_trend",
] + [f"power_{lo}_{hi}" for lo, hi in BANDS_HZ]
WINDOW_FEATURES = [f"{q}_w{i + 1}" for i in range(N_WINDOWS) for q in ("mean", "p90", "drops")]
CHAIN_FEATURES = [
    "stick_stiffness",
    "stiffness_over_level",
    "first_rise_stiffness",
    "first_rise_exponent",
    "drop_fall_rate",
]
POSITION_FEATURES = ["k_direct", "tether_lag"]
SPIN_FEATURES = ["spin_mean", "spin_abs_mean"]
FEATURES = (
    BASE_FEATURES
    + ["rise_time", "drop_duration", "min", "buried_time"]
    + WINDOW_FEATURES
    + CHAIN_FEATURES
)
BURIED_WINDOW_S = 0.05
BURIED_LEVEL = 0.15

TIME_FEATURES = {
    "drop_duration",
    "first_peak_time",
    "rise_time",
    "wait_median",
    "tether_lag",
    "buried_time",
}
COUNT_FEATURES = {f"drops_w{i + 1}" for i in range(N_WINDOWS)}


def feature_names(positions: bool, spin: bool = False) -> list[str]:
    """The features compared: with position channels also :data:`POSITION_FEATURES`, with the
    spin channel also :data:`SPIN_FEATURES`."""
    return FEATURES + (POSITION_FEATURES if positions else []) + (SPIN_FEATURES if spin else [])


def resolution(rate_hz: float) -> dict:
    """The smallest change a feature can show: one sample for times, one for counts. The
    ensemble's spread is not allowed below it."""
    return {**{n: 1.0 / rate_hz for n in TIME_FEATURES}, **{n: 1.0 for n in COUNT_FEATURES}}


def _theil_sen(x: np.ndarray, y: np.ndarray, max_points: int = 200) -> float:
    """Robust slope dy/dx (median of pairwise slopes); thinned to `max_points` for speed."""
    if len(x) > max_points:
        k = np.linspace(0, len(x) - 1, max_points).astype(int)
        x, y = x[k], y[k]
    return float(stats.theilslopes(y, x)[0])


def chain_features(t: np.ndarray, f: np.ndarray, drops: list[tuple[int, int]], v: float) -> dict:
    """The statistics of the loading phases (module docstring); NaN where undefined."""
    out = {n: np.nan for n in CHAIN_FEATURES}
    slopes = [
        _theil_sen(t[q : p + 1], f[q : p + 1])
        for (_, q), (p, _) in zip(drops[:-1], drops[1:])
        if p - q >= 5
    ]
    if slopes:
        out["stick_stiffness"] = float(np.median(slopes)) / v
        peaks = np.median([f[p] for p, _ in drops])
        if peaks > 0:
            out["stiffness_over_level"] = out["stick_stiffness"] / float(peaks)
    # how fast the drops fall, per newton of drop: the steepest fall between two samples over the
    # drop's size (median over drops). A gain leaves it alone; a low-pass caps it (the filter
    # follows a step at about its own rate 2 pi f_c); a softer chain lowers it a little (the
    # intruder slips on a spring of longer period)
    rate = 1.0 / float(np.median(np.diff(t))) if len(t) > 1 else np.nan
    falls = [
        -float(np.min(np.diff(f[p : q + 1]))) * rate / (f[p] - f[q])
        for p, q in drops
        if q > p and f[p] > f[q]
    ]
    if falls:
        out["drop_fall_rate"] = float(np.median(falls))
    end = drops[0][0] if drops else int(np.argmax(f))
    peak = f[end]
    if peak > 0 and end >= 5:
        rise = slice(0, end + 1)
        m = (f[rise] >= 0.1 * peak) & (f[rise] <= 0.6 * peak) & (t[rise] > 0)
        if m.sum() >= 5:
            tt, ff = t[rise][m], f[rise][m]
            out["first_rise_stiffness"] = _theil_sen(tt, ff) / v
            out["first_rise_exponent"] = float(np.polyfit(np.log(tt), np.log(ff), 1)[0])
    return out


def position_features(tr: Trace, v: float) -> dict:
    if not tr.has_positions:
        return {n: np.nan for n in POSITION_FEATURES}
    ext = tr.tether - tr.intruder
    late = tr.t >= 0.5 * tr.t[-1]
    compliance = _theil_sen(tr.f, ext, 300)  # d(extension)/dT [m/N]
    return {
        "k_direct": 1.0 / compliance if compliance > 0 else np.nan,
        "tether_lag": float(np.median(tr.t[late] - tr.onset - tr.tether[late] / v))
        if late.any()
        else np.nan,
    }


def spin_features(tr: Trace, drops: list[tuple[int, int]]) -> dict:
    """Mean spin and mean |spin| from the first slip on (NaN without the channel)."""
    if not tr.has_spin:
        return {n: np.nan for n in SPIN_FEATURES}
    w = np.asarray(tr.spin, float)[drops[0][0] if drops else 0 :]
    if len(w) == 0:
        return {n: np.nan for n in SPIN_FEATURES}
    return {"spin_mean": float(w.mean()), "spin_abs_mean": float(np.abs(w).mean())}


def buried_until(t: np.ndarray, f: np.ndarray) -> float:
    """The last time the BURIED_WINDOW_S running mean of f exceeds BURIED_LEVEL times its
    90th percentile (the end of the trace if it never falls below)."""
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(BURIED_WINDOW_S / dt)))
    m = np.convolve(f, np.ones(n) / n, mode="same")
    above = np.flatnonzero(m > BURIED_LEVEL * np.percentile(f, 90))
    return float(t[above[-1]]) if len(above) else float(t[-1])


def features(tr: Trace, drop_min: float, v: float) -> dict:
    """The signature of a trace that starts at t = 0 (the drag start); `v` the drag rate [m/s]
    (the recorded drag's: the set-up's V from its decks, or ``--set V=...``).
    Statistics over the buried part of the trace (see ``buried_time``)."""
    buried = buried_until(np.asarray(tr.t, float), np.asarray(tr.f, float))
    tr = tr.cut(max(buried, min(0.1, float(tr.t[-1]))))
    t, f = np.asarray(tr.t, float), np.asarray(tr.f, float)
    out = {k: val for k, val in signature(t, f, drop_min).items() if k in BASE_FEATURES}
    out["buried_time"] = buried
    drops = find_drops(t, f, drop_min)
    out["drop_duration"] = float(np.median([t[q] - t[p] for p, q in drops])) if drops else 0.0
    # the lowest tension after the first slip (a slack wire reads 0; the initial rise is excluded)
    after = f[drops[0][1] :] if drops else f
    out["min"] = float(np.percentile(after, 1))
    # rise: first time the trace reaches half of its first drop's peak (or of p90 without drops)
    target = 0.5 * (f[drops[0][0]] if drops else np.percentile(f, 90))
    above = np.flatnonzero(f >= target)
    out["rise_time"] = float(t[above[0]]) if len(above) else np.nan
    edges = np.linspace(t[0], t[-1], N_WINDOWS + 1)
    for i in range(N_WINDOWS):
        m = (t >= edges[i]) & (t <= edges[i + 1])
        out[f"mean_w{i + 1}"] = float(f[m].mean())
        out[f"p90_w{i + 1}"] = float(np.percentile(f[m], 90))
        out[f"drops_w{i + 1}"] = float(sum(1 for p, _ in drops if edges[i] <= t[p] < edges[i + 1]))
    out.update(chain_features(t, f, drops, v))
    out.update(position_features(tr, v))
    out.update(spin_features(tr, drops))
    return out
