"""The measuring chain that sees the model as the recording was seen.

:func:`virtual` turns a simulated drag into a virtual recording: an unloaded lead-in, the
recording's sampling rate and noise, the effects of the measuring chain under test, then the
*same* start detection and zeroing as the recording. The start detection's error thereby
belongs to the ensemble's spread rather than to the mismatch.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import recording as rec
from .recording import Trace
from ..schema import SPIN

LEAD_S = 0.05  # the lead-in of a virtual recording [s]


def as_recorded(
    sim: pd.DataFrame, times: np.ndarray, noise_sd: float, seed: int, chain: list | tuple = ()
) -> np.ndarray:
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


def virtual(
    sim: pd.DataFrame,
    rate: float,
    noise: float,
    t_end: float,
    seed: int,
    chain: list | tuple = (),
    position_noise: dict | float | None = None,
    spin_noise: float | None = None,
) -> Trace:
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
            x = np.interp(
                ts,
                np.concatenate([[0.0], st]),
                np.concatenate([[sim[c].iloc[0]], sim[c].to_numpy(float)]),
            )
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
        if SPIN not in sim.columns:
            raise ValueError(
                f"the recording has the spin channel {SPIN}, the simulated drag "
                "does not (a drag of decks older than the channel)"
            )
        # before the drag the intruder rests in the settled bed: no spin in the lead-in
        w = np.where(t < LEAD_S, 0.0, np.interp(ts, st, sim[SPIN].to_numpy(float), left=0.0))
        if spin_noise > 0:
            w = w + np.random.default_rng(seed + 104729).normal(0.0, spin_noise, len(w))
        w0 = float(np.median(w[before])) if before.sum() else 0.0
        spin = w[keep] - w0
    return Trace(t[keep] - start, f[keep] - zero, tether, intruder, spin, onset)
