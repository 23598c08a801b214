"""Stage 2 of the diagnosis: the recording, and the measuring chain that sees the model as the
recording was seen.

:class:`Recording` reads and validates a load-cell recording
(:func:`intruder.diagnosis.recording.read_recording`), finds the drag start
(:func:`~intruder.diagnosis.recording.detect_start`), takes the load-cell zero and the noise
from the samples before the start, and keeps the optional position channels
(``tether_x_m``, ``intruder_x_m``) and spin channel (``intruder_wy_rad_s``) referred to their
values before the start.

:func:`virtual` turns a simulated drag into a virtual recording: an unloaded lead-in, the
recording's sampling rate and noise, the effects of the measuring chain under test, then the
*same* start detection and zeroing as the recording. The start detection's error thereby
belongs to the ensemble's spread rather than to the mismatch.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import median_abs_deviation

from . import recording as rec

LEAD_S = 0.05  # the lead-in of a virtual recording [s]


@dataclass
class Trace:
    """A trace from its drag start: t [s], tension [N] zeroed, positions [m] and spin [rad/s]
    (or None) relative to their values before the start; `onset` [s] when the tether began to
    move, from the tether channel (:func:`intruder.diagnosis.recording.motion_onset`), on the
    same clock (negative: before the tension-based start; 0 when not measured)."""
    t: np.ndarray
    f: np.ndarray
    tether: np.ndarray | None = None
    intruder: np.ndarray | None = None
    spin: np.ndarray | None = None
    onset: float = 0.0

    def cut(self, t_end: float) -> "Trace":
        k = self.t <= t_end
        return Trace(self.t[k], self.f[k], *(None if x is None else x[k]
                                             for x in (self.tether, self.intruder, self.spin)),
                     onset=self.onset)

    @property
    def has_positions(self) -> bool:
        return self.tether is not None and self.intruder is not None

    @property
    def has_spin(self) -> bool:
        return self.spin is not None


class Recording:
    """A recording read, validated and aligned: times from the drag start, zeroed tension."""

    def __init__(self, path: Path, expected_peak: float | None = None):
        self.path = Path(path)
        df = rec.read_recording(path, expected_peak)
        t = df["time_s"].to_numpy(float)
        f = df["tension_N"].to_numpy(float)
        self.start = rec.detect_start(t, f)
        before = t < self.start
        if before.sum() < 10:
            raise rec.RecordingError(f"{path}: fewer than 10 samples before the drag start at "
                                     f"{self.start:.4f} s; the noise and zero cannot be measured")
        self.zero = float(np.median(f[before]))
        # the normal-consistent MAD, about the median (the zero)
        self.noise = float(median_abs_deviation(f[before], scale="normal"))
        self.rate = 1.0 / float(np.median(np.diff(t)))
        keep = t >= self.start
        pos = {}
        # each encoder's own noise, so that the model's positions get it channel by channel
        # (one level for both, the larger, put the rig's 0.15-0.45 mm intruder noise on the
        # model's tether too, whose encoder reads 0.015 mm)
        self.position_noise = {}
        self.onset, self.onset_error = 0.0, None
        # the recording's own measurement sd of a feature, where the model's ensemble does not
        # carry it: the tether's lag, through its onset (rec.onset_sd)
        self.feature_error: dict[str, float] = {}
        if all(c in df.columns for c in rec.OPTIONAL):
            for c in rec.OPTIONAL:
                x = df[c].to_numpy(float)
                x0 = float(np.median(x[before]))
                pos[c] = x[keep] - x0
                self.position_noise[c] = float(median_abs_deviation(x[before], scale="normal"))
            try:  # refused only if the positions are used (Diagnosis), not by --no-positions
                xt = df["tether_x_m"].to_numpy(float)
                fit = rec.onset_fit(t, xt)
                self.onset = fit["t0"] - self.start
                self.feature_error["tether_lag"] = rec.onset_sd(t, xt, fit=fit)
            except rec.RecordingError as e:
                self.onset_error = f"{path}: {e}; without it the positions cannot be used (--no-positions)"
        # the spin channel, zeroed as the load cell is (a gyroscope's bias)
        self.spin_noise = None
        spin = None
        if rec.SPIN in df.columns:
            w = df[rec.SPIN].to_numpy(float)
            spin = w[keep] - float(np.median(w[before]))
            self.spin_noise = float(median_abs_deviation(w[before], scale="normal"))
        self.trace = Trace(t[keep] - self.start, f[keep] - self.zero,
                           pos.get("tether_x_m"), pos.get("intruder_x_m"), spin, self.onset)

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


def as_recorded(sim: pd.DataFrame, times: np.ndarray, noise_sd: float, seed: int,
                chain: list | tuple = ()) -> np.ndarray:
    """A simulated tension trace as the load cell would have recorded it at `times` (s after
    the drag start), through the measuring-chain effects `chain` [(effect, value), ...]."""
    t = np.concatenate([[0.0], sim["time_s"].to_numpy(float)])
    f = np.concatenate([[0.0], sim["tension_N"].to_numpy(float)])
    for effect, value in chain:
        f = effect.apply(t, f, value)
    seen = np.interp(times, t, f)
    if noise_sd > 0:
        seen = seen + np.random.default_rng(seed).normal(0.0, noise_sd, len(times))
    return seen


def virtual(sim: pd.DataFrame, rate: float, noise: float, t_end: float, seed: int,
            chain: list | tuple = (), position_noise: dict | float | None = None,
            spin_noise: float | None = None) -> Trace:
    """A simulated drag seen exactly as the recording was: a quiet lead-in, the recording's rate
    and noise, the chain's effects, the same start detection and zeroing; cut at `t_end`.
    With `position_noise` (not None) the tether and intruder positions are kept too, each with
    its channel's noise ({channel: sd}, or one sd for both); with `spin_noise` (not None) the
    intruder's spin (the drag's ``intruder_wy_rad_s``) with that noise."""
    t = np.arange(0.0, LEAD_S + t_end + 0.02, 1.0 / rate)
    ts = np.clip(t - LEAD_S, 0.0, None)
    f = as_recorded(sim, ts, noise, seed, chain)
    try:
        start = rec.detect_start(t, f)
    except rec.RecordingError:  # a drag that never loads the wire above the noise
        start = LEAD_S
    before = t < start
    zero = float(np.median(f[before])) if before.sum() else 0.0
    keep = (t >= start) & (t - start <= t_end)
    tether = intruder = None
    onset = 0.0
    st = sim["time_s"].to_numpy(float)
    if position_noise is not None:
        rng = np.random.default_rng(seed + 7919)
        out = []
        for c in ("tether_x_m", "intruder_x_m"):
            x = np.interp(ts, np.concatenate([[0.0], st]),
                          np.concatenate([[sim[c].iloc[0]], sim[c].to_numpy(float)]))
            sd = position_noise.get(c, 0.0) if isinstance(position_noise, dict) else position_noise
            x = x + rng.normal(0.0, sd, len(x)) if sd > 0 else x
            x0 = float(np.median(x[before])) if before.sum() else float(x[0])
            out.append(x[keep] - x0)
            if c == "tether_x_m":
                try:
                    onset = rec.motion_onset(t, x) - start
                except rec.RecordingError:  # a tether that never moves: the drag's own start
                    onset = LEAD_S - start
        tether, intruder = out
    spin = None
    if spin_noise is not None:
        if rec.SPIN not in sim.columns:
            raise ValueError(f"the recording has the spin channel {rec.SPIN}, the simulated drag "
                             "does not (a drag of decks older than the channel)")
        # before the drag the intruder rests in the settled bed: no spin in the lead-in
        w = np.where(t < LEAD_S, 0.0, np.interp(ts, st, sim[rec.SPIN].to_numpy(float), left=0.0))
        if spin_noise > 0:
            w = w + np.random.default_rng(seed + 104729).normal(0.0, spin_noise, len(w))
        w0 = float(np.median(w[before])) if before.sum() else 0.0
        spin = w[keep] - w0
    return Trace(t[keep] - start, f[keep] - zero, tether, intruder, spin, onset)
