"""The rig's measuring chain: pulley, load cell and amplifier, data logger, encoders.

Input: the wire tension and positions the rig's deck (`rig.in`) writes every
couple of timesteps during the drag (``wire.csv``: the continuous signal, taken as
piecewise linear between its rows). Output: a recording as the lab's logger writes
it, sampled at `rate_hz` with an idle lead-in before the piston starts.

Order of the chain, as in the lab:

1. pulley: the wire runs over a fixed, non-rotating guide (a capstan) with wrap
   angle `WRAP`; while the wire slides toward the piston the load cell, on the
   piston side, reads T exp(mu theta s(v)), s(v) = tanh(v / V_SLIP) (Coulomb
   friction regularised below V_SLIP: a wire at rest carries no friction);
2. load cell + amplifier: a second-order Butterworth low-pass of cut-off f_c,
   discretised here by the bilinear transform with pre-warping on a fine uniform
   grid (`FINE_HZ`), applied to the continuous signal before it is sampled;
3. logger: samples at `rate_hz` with a random phase, adds a zero offset, Gaussian
   noise of `noise_N` and rounds to the ADC's step `ADC_STEP_N`;
4. encoders (second and third copies of the recording): the piston's linear encoder
   (resolution `TETHER_STEP_M`, noise `TETHER_SD_M`) and a tracking camera on the
   intruder (resolution `INTRUDER_STEP_M`, noise `INTRUDER_SD_M`), both in box
   coordinates;
5. gyroscope (third copy only): a MEMS rate sensor inside the intruder, axis along y,
   with its own first-order bandwidth `GYRO_BANDWIDTH_HZ`, a constant bias `GYRO_BIAS`,
   white noise `GYRO_SD` and a 16-bit step over +-350 rad/s (the recording carries the bias:
   the reader must take its zero from the idle lead-in).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

WRAP = 2 * math.pi / 3  # the rig's pulley turns the wire by 120 deg (piston mounted inclined)
V_SLIP = 0.01  # [m/s] friction regularisation of the capstan
FINE_HZ = 20000.0  # fine grid of the continuous signal (the filter runs on it)
ADC_STEP_N = 0.05  # logger resolution [N]
TETHER_STEP_M = 1e-5  # piston encoder resolution [m]
TETHER_SD_M = 2e-5  # piston encoder noise [m]
INTRUDER_STEP_M = 1e-4  # tracking camera resolution [m]
INTRUDER_SD_M = 3e-4  # tracking camera noise [m]
GYRO_BANDWIDTH_HZ = 100.0  # gyroscope bandwidth (first order) [Hz]
GYRO_BIAS = 0.35  # gyroscope zero-rate offset [rad/s]
GYRO_SD = 0.6  # gyroscope noise at the logger's rate [rad/s]
GYRO_STEP = 700.0 / 65536  # gyroscope resolution [rad/s] (16 bits over +-350 rad/s)


def capstan_factor(mu: float, v_wire: np.ndarray | float, theta: float = WRAP) -> np.ndarray:
    """Load cell reading / wire tension at the intruder side of the pulley."""
    return np.exp(mu * theta * np.tanh(np.asarray(v_wire, float) / V_SLIP))


def butterworth2_coefficients(fc: float, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """b, a of the 2nd-order Butterworth H(s) = w^2 / (s^2 + sqrt2 w s + w^2) under the
    bilinear transform s = 2 fs (1 - 1/z) / (1 + 1/z), w pre-warped so that the digital
    filter's -3 dB point is exactly fc."""
    if not 0 < fc < fs / 2:
        raise ValueError(f"cut-off {fc} Hz must lie between 0 and fs/2 = {fs / 2} Hz")
    w = 2 * fs * math.tan(math.pi * fc / fs)
    k = 2 * fs
    a0 = k * k + math.sqrt(2) * w * k + w * w
    b = np.array([w * w, 2 * w * w, w * w]) / a0
    a = np.array([1.0, 2 * (w * w - k * k) / a0, (k * k - math.sqrt(2) * w * k + w * w) / a0])
    return b, a


def lowpass(x: np.ndarray, fc: float, fs: float) -> np.ndarray:
    """The load cell + amplifier on a uniformly sampled signal at rest before its first
    sample (the lead-in: the filter starts from zero state)."""
    b, a = butterworth2_coefficients(fc, fs)
    return signal.lfilter(b, a, np.asarray(x, float))


@dataclass
class ChainSettings:
    rate_hz: float = 1000.0
    noise_N: float = 0.3
    zero_N: float = 0.0  # zero offset of the load cell + amplifier
    lead_in_s: float = 0.1  # idle, unloaded time before the piston starts
    phase_s: float = 0.0  # logger's first sample after the start of the lead-in, in [0, 1/rate)
    mu_pulley: float = 0.0  # capstan friction (0: a frictionless pulley)
    cutoff_hz: float = math.inf  # load cell + amplifier bandwidth (inf: far above the logger's)
    seed: int = 0  # noise draws


def read_wire(path: Path) -> dict:
    data = np.genfromtxt(path, delimiter=",", names=True)
    if data.size < 10:
        raise ValueError(f"{path}: only {data.size} rows")
    return {k: np.asarray(data[k], float) for k in data.dtype.names}


def record(wire: dict, s: ChainSettings) -> dict:
    """The recording (columns as arrays) from the deck's continuous signal."""
    t = wire["t_s"]
    # the continuous signal on the fine grid, from the start of the lead-in (times from it)
    t_end = float(t[-1]) + s.lead_in_s
    tf = np.arange(0.0, t_end, 1.0 / FINE_HZ)
    td = tf - s.lead_in_s  # time since the piston started
    tension = np.interp(td, t, wire["T_wire_N"], left=0.0)
    v_wire = np.interp(td, t, wire["tether_v_m_s"], left=0.0)
    if s.mu_pulley > 0:
        tension = tension * capstan_factor(s.mu_pulley, v_wire)
    if np.isfinite(s.cutoff_hz):
        tension = lowpass(tension, s.cutoff_hz, FINE_HZ)
    xt = np.interp(td, t, wire["tether_x_m"])
    xi = np.interp(td, t, wire["intruder_x_m"])
    # rows written before the gyroscope column existed have none: the recording then has no spin
    wy = (
        first_order(np.interp(td, t, wire["omega_y_rad_s"], left=0.0), GYRO_BANDWIDTH_HZ, FINE_HZ)
        if "omega_y_rad_s" in wire
        else None
    )
    # the logger
    ts = np.arange(s.phase_s, tf[-1], 1.0 / s.rate_hz)
    rng = np.random.default_rng(s.seed)
    seen = np.interp(ts, tf, tension) + s.zero_N + rng.normal(0.0, s.noise_N, len(ts))
    seen = np.round(seen / ADC_STEP_N) * ADC_STEP_N
    x_t = np.interp(ts, tf, xt) + rng.normal(0.0, TETHER_SD_M, len(ts))
    x_i = np.interp(ts, tf, xi) + rng.normal(0.0, INTRUDER_SD_M, len(ts))
    out = {
        "time_s": ts - ts[0],
        "tension_N": seen,
        "tether_x_m": np.round(x_t / TETHER_STEP_M) * TETHER_STEP_M,
        "intruder_x_m": np.round(x_i / INTRUDER_STEP_M) * INTRUDER_STEP_M,
    }
    if wy is not None:
        g = np.interp(ts, tf, wy) + GYRO_BIAS + rng.normal(0.0, GYRO_SD, len(ts))
        out["intruder_wy_rad_s"] = np.round(g / GYRO_STEP) * GYRO_STEP
    return out


def first_order(x: np.ndarray, fc: float, fs: float) -> np.ndarray:
    """A first-order low-pass wc / (s + wc) of cut-off `fc` on a grid of rate `fs` (bilinear
    transform, pre-warped: wc = 2 fs tan(pi fc / fs)), from zero state."""
    wc = 2 * fs * math.tan(math.pi * fc / fs)
    b = np.array([wc, wc]) / (2 * fs + wc)
    a = np.array([1.0, (wc - 2 * fs) / (2 * fs + wc)])
    return signal.lfilter(b, a, np.asarray(x, float))


def write_csv(rec: dict, path: Path, positions: bool, spin: bool = False) -> None:
    cols = (
        ["time_s", "tension_N"]
        + (["tether_x_m", "intruder_x_m"] if positions else [])
        + (["intruder_wy_rad_s"] if spin else [])
    )
    fmts = {
        "time_s": "%.4f",
        "tension_N": "%.2f",
        "tether_x_m": "%.5f",
        "intruder_x_m": "%.4f",
        "intruder_wy_rad_s": "%.4f",
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    np.savetxt(
        tmp,
        np.column_stack([rec[c] for c in cols]),
        delimiter=",",
        fmt=[fmts[c] for c in cols],
        header=",".join(cols),
        comments="",
    )
    tmp.replace(path)
