"""Events of a drag, resolved in time: sticks, tension peaks and the initial load-up.

The events are read from a drag's *fast* series (``fast.csv``: time, tether and intruder
position, intruder velocity, tension), which ``drag.in`` samples every
``min(sample_dt, P / fast_per_period)`` with

    P = 2 pi sqrt(m / K)

the period of the intruder (mass m) on the spring (stiffness K): the shortest time on which
the tension can change. The full series (``series.csv``, every ``sample_dt`` = 0.5 ms) is too
coarse for a stiff spring: at K = 100 kN/m, P = 0.74 ms for a 10 mm grain, and a load-up of
20 N at 0.25 m/s takes 0.8 ms.

Definitions (parameters as module constants; docs/study.md, "Events"):

- a sample is *stuck* when the intruder's velocity along the drag is below ``STICK_SPEED``
  (10 %) of the drag rate V;
- a *stick* is a maximal run of stuck samples lasting at least ``MIN_STICK_PERIODS`` (1/4) of
  P. An intruder oscillating freely on the spring, x = Vt - (V/w) sin wt, is below 0.1 V for
  0.144 P of every period; a stick shorter than P/4 is such a trough of the oscillation, not
  the bed holding the intruder while the spring loads it;
- *stick-slip* is present when a drag sticks at least twice in the averaging window and the
  sticks take at least ``STICK_SLIP_FRACTION`` (5 %) of the window's time;
- a *tension peak* is a local maximum of T whose prominence (scipy.signal.find_peaks) is at
  least ``PEAK_PROMINENCE`` (10 %) of the window's mean tension; its *drop* is the fall to
  the lowest T before the next peak;
- a *large* peak has a prominence of at least ``LARGE_PEAK_PROMINENCE`` (1/2) of the mean
  tension; their *decay* along the window is the mean height of those in the window's second
  half (in x) over that of those in its first half;
- the *load-up*: T rises from 0 until the intruder first moves faster than the tether
  (dT/dt = K (V - v) < 0 from then on): the first tension maximum, at t_c, with the critical
  tension T_c. Its linearity is the R^2 of a straight line through T(t) on [0, t_c], its
  slope ratio the fitted slope over K V (1: the intruder did not move while loaded), its
  curvature the slope of the second half of [0, t_c] over that of the first half (> 1: the
  rise steepens, < 1: it softens); its first drop the fall of T after t_c, to the lowest T
  before T regains T_c, as a fraction of T_c (the first slip). An intruder that never outruns
  the tether loads up over the whole drag: t_c is its end and there is no first drop.

A drag's events are *resolved* when the fast series samples at least every P / 4.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .schema import FAST_COLUMNS

STICK_SPEED = 0.10
MIN_STICK_PERIODS = 0.25
STICK_SLIP_FRACTION = 0.05
PEAK_PROMINENCE = 0.10
#: a *large* tension peak (Fig. 3's "relatively large force peaks") rises at least half the
#: window's mean tension above its surroundings
LARGE_PEAK_PROMINENCE = 0.5
#: the archive keeps every stuck run of at least this many periods and every peak of at
#: least this prominence (a fraction of the mean tension), so that the rules' thresholds
#: can be re-applied to the archived events
ARCHIVE_STICK_PERIODS = 0.125
ARCHIVE_PEAK_PROMINENCE = 0.02
#: the events are resolved when the sampling interval is at most P / RESOLVED_PER_PERIOD
RESOLVED_PER_PERIOD = 4.0

NAN = float("nan")


def fast_from_series(series: pd.DataFrame) -> pd.DataFrame:
    """The spring's channels of a full series, for a drag without a fast series."""
    return series[[c for c in FAST_COLUMNS if c in series]]


def spring_period(summary: dict) -> float:
    """P = 2 pi sqrt(m / K) [s] from drag.txt (its spring_period_s, else the intruder's mass
    from delta and the Table 1 density 2650 kg/m3)."""
    if summary.get("spring_period_s"):
        return float(summary["spring_period_s"])
    m = summary.get("intruder_mass_kg") or 2650.0 * math.pi / 6 * summary["delta_m"] ** 3
    return 2 * math.pi * math.sqrt(m / summary["K_N_per_m"])


def sampling_interval(fast: pd.DataFrame) -> float:
    t = fast["time_s"].to_numpy()
    return float(np.median(np.diff(t))) if len(t) > 1 else NAN


def window_mask(x: np.ndarray, summary: dict) -> np.ndarray:
    """The paper's averaging window: x_start + 2 delta <= x <= x_stop (4 to 18 delta)."""
    return (x >= summary["x_start_m"] + 2 * summary["delta_m"]) & (x <= summary["x_stop_m"])


def stuck_runs(
    fast: pd.DataFrame, v_drag: float, min_duration: float, stick_speed: float = STICK_SPEED
) -> pd.DataFrame:
    """Maximal runs of samples with v < stick_speed V lasting at least `min_duration` [s].

    Columns: start_s, end_s (the first and last stuck sample), duration_s (end - start plus one
    sampling interval), x_m (the intruder's position at the start), tension_start_N,
    tension_end_N (T at the last stuck sample: the tension the bed held)."""
    t = fast["time_s"].to_numpy()
    stuck = fast["intruder_vx_m_s"].to_numpy() < stick_speed * v_drag
    edges = np.diff(np.concatenate([[0], stuck.astype(np.int8), [0]]))
    a, b = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    dt = sampling_interval(fast)
    dur = (t[b] - t[a] + (dt if np.isfinite(dt) else 0.0)) if len(a) else np.array([])
    keep = dur >= min_duration
    a, b, dur = a[keep], b[keep], dur[keep]
    tension = fast["tension_N"].to_numpy()
    x = fast["intruder_x_m"].to_numpy()
    return pd.DataFrame(
        {
            "start_s": t[a],
            "end_s": t[b],
            "duration_s": dur,
            "x_m": x[a],
            "tension_start_N": tension[a],
            "tension_end_N": tension[b],
        }
    )


def tension_peaks(fast: pd.DataFrame, prominence_n: float) -> pd.DataFrame:
    """Local maxima of T with at least `prominence_n` [N] prominence, and the drop after each
    (to the lowest T before the next peak, or before the end). Columns: time_s, x_m,
    tension_N, prominence_N, drop_N."""
    from scipy.signal import find_peaks

    tension = fast["tension_N"].to_numpy()
    cols = ["time_s", "x_m", "tension_N", "prominence_N", "drop_N"]
    if len(tension) < 3 or not np.isfinite(prominence_n) or prominence_n <= 0:
        return pd.DataFrame(columns=cols)
    idx, props = find_peaks(tension, prominence=prominence_n)
    ends = np.append(idx[1:], len(tension))
    drops = [tension[i] - tension[i:e].min() for i, e in zip(idx, ends)]
    return pd.DataFrame(
        {
            "time_s": fast["time_s"].to_numpy()[idx],
            "x_m": fast["intruder_x_m"].to_numpy()[idx],
            "tension_N": tension[idx],
            "prominence_N": props["prominences"],
            "drop_N": drops,
        },
        columns=cols,
    )


def load_up(fast: pd.DataFrame, summary: dict) -> dict:
    """The initial rise of T up to the first time the intruder outruns the tether."""
    out = {
        "critical_time_s": NAN,
        "critical_tension_N": NAN,
        "rise_r2": NAN,
        "rise_slope_ratio": NAN,
        "rise_curvature": NAN,
        "rise_samples": 0,
        "first_drop_fraction": NAN,
        "outruns_tether": False,
    }
    v_drag, k = summary["V_m_per_s"], summary["K_N_per_m"]
    t = fast["time_s"].to_numpy()
    v = fast["intruder_vx_m_s"].to_numpy()
    tension = fast["tension_N"].to_numpy()
    over = np.flatnonzero(v > v_drag)
    c = int(over[0]) if len(over) else len(t) - 1
    if c < 4:
        return out
    out.update(
        critical_time_s=float(t[c]),
        critical_tension_N=float(tension[c]),
        rise_samples=int(c + 1),
        outruns_tether=bool(len(over)),
    )
    if len(over):
        regain = np.flatnonzero(tension[c + 1 :] >= tension[c])
        end = c + 1 + (int(regain[0]) if len(regain) else len(tension) - c - 1)
        if end > c + 1 and tension[c] > 0:
            out["first_drop_fraction"] = float((tension[c] - tension[c:end].min()) / tension[c])
    tt, tn = t[: c + 1], tension[: c + 1]
    slope, icept = np.polyfit(tt, tn, 1)
    resid = tn - (slope * tt + icept)
    ss = float(((tn - tn.mean()) ** 2).sum())
    out["rise_r2"] = float(1 - (resid**2).sum() / ss) if ss > 0 else NAN
    out["rise_slope_ratio"] = float(slope / (k * v_drag))
    h = (c + 1) // 2
    if h >= 2 and c + 1 - h >= 2:
        s1 = np.polyfit(tt[:h], tn[:h], 1)[0]
        s2 = np.polyfit(tt[h:], tn[h:], 1)[0]
        out["rise_curvature"] = float(s2 / s1) if s1 > 0 else NAN
    return out


def drag_events(fast: pd.DataFrame, summary: dict) -> dict:
    """Every event table of a drag at the archive's generous thresholds (``sticks``,
    ``peaks``: DataFrames) and its scalar event measures (``measures``: dict)."""
    period = spring_period(summary)
    v_drag = summary["V_m_per_s"]
    x = fast["intruder_x_m"].to_numpy()
    t = fast["time_s"].to_numpy()
    in_w = window_mask(x, summary)
    dt = sampling_interval(fast)
    mean_t = float(fast["tension_N"][in_w].mean()) if in_w.any() else NAN
    runs_all = stuck_runs(fast, v_drag, ARCHIVE_STICK_PERIODS * period)
    peaks_all = tension_peaks(fast, ARCHIVE_PEAK_PROMINENCE * mean_t)
    m = {
        "event_dt_s": dt,
        "spring_period_s": period,
        "events_resolved": bool(np.isfinite(dt) and dt <= period / RESOLVED_PER_PERIOD),
        "min_tension_window_N": float(fast["tension_N"][in_w].min()) if in_w.any() else NAN,
        "max_tension_N": float(fast["tension_N"].max()) if len(fast) else NAN,
    }
    m.update(load_up(fast, summary))
    t_w = (t[in_w][-1] - t[in_w][0] + dt) if in_w.sum() > 1 else NAN
    m["window_time_s"] = float(t_w)
    m.update(window_event_measures(runs_all, peaks_all, summary, t_w, mean_t))
    return {"sticks": runs_all, "peaks": peaks_all, "measures": m}


def window_event_measures(
    sticks: pd.DataFrame,
    peaks: pd.DataFrame,
    summary: dict,
    window_time: float,
    mean_tension: float,
    min_stick_periods: float = MIN_STICK_PERIODS,
    peak_prominence: float = PEAK_PROMINENCE,
) -> dict:
    """The stick and peak measures of the averaging window, from the event tables (the
    archived ones included): stick_count, stick_fraction, mean_stick_duration_s, stick_slip,
    peak_count, peak_rate_per_s, mean_peak_drop_N."""
    period = spring_period(summary)
    lo = summary["x_start_m"] + 2 * summary["delta_m"]
    hi = summary["x_stop_m"]
    s = (
        sticks[
            (sticks["duration_s"] >= min_stick_periods * period)
            & (sticks["x_m"] >= lo)
            & (sticks["x_m"] <= hi)
        ]
        if len(sticks)
        else sticks
    )
    p = (
        peaks[
            (peaks["prominence_N"] >= peak_prominence * mean_tension)
            & (peaks["x_m"] >= lo)
            & (peaks["x_m"] <= hi)
        ]
        if len(peaks)
        else peaks
    )
    n = len(s)
    frac = (
        float(s["duration_s"].sum() / window_time)
        if np.isfinite(window_time) and window_time > 0
        else NAN
    )
    big = p[p["prominence_N"] >= LARGE_PEAK_PROMINENCE * mean_tension] if len(p) else p
    mid = 0.5 * (lo + hi)
    first, second = big[big["x_m"] < mid], big[big["x_m"] >= mid]
    decay = (
        float(second["tension_N"].mean() / first["tension_N"].mean())
        if len(first) and len(second)
        else NAN
    )
    return {
        "large_peak_count": int(len(big)),
        "large_peak_decay": decay,
        "stick_count": int(n),
        "stick_fraction": frac,
        "mean_stick_duration_s": float(s["duration_s"].mean()) if n else 0.0,
        "stick_slip": bool(n >= 2 and np.isfinite(frac) and frac >= STICK_SLIP_FRACTION),
        "peak_count": int(len(p)),
        "peak_rate_per_s": float(len(p) / window_time)
        if np.isfinite(window_time) and window_time > 0
        else NAN,
        "mean_peak_drop_N": float(p["drop_N"].mean()) if len(p) else NAN,
    }


def stuck_at(
    times: np.ndarray,
    sticks: pd.DataFrame,
    period: float,
    min_stick_periods: float = MIN_STICK_PERIODS,
) -> np.ndarray:
    """Whether each time lies inside a stick (of at least min_stick_periods P): how the full
    series' samples (chains, 0.5 ms) are classed as stick or slip from the resolved events."""
    times = np.asarray(times, dtype=float)
    out = np.zeros(len(times), dtype=bool)
    if not len(sticks):
        return out
    s = sticks[sticks["duration_s"] >= min_stick_periods * period]
    for a, b in zip(s["start_s"].to_numpy(), s["end_s"].to_numpy()):
        out |= (times >= a) & (times <= b)
    return out
