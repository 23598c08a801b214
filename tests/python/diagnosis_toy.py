"""The diagnosis on a toy whose answers are known, shared by the diagnosis's test files: a
spring-block stick-slip (exact chain and ramp effects, a bimodal bed) behind the simulator's
interface, recordings of it, and small synthetic records."""
import math

import numpy as np
import pandas as pd

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import recording as rec
from intruder.diagnosis import report, stats
from intruder.diagnosis.chain import as_recorded


def toy_drag(
    packing: int,
    k: float = 20000.0,
    v: float = 1.0,
    ramp: float = 0.0,
    duration: float = 0.8,
    dt: float = 5e-4,
) -> pd.DataFrame:
    """A spring-block stick-slip: the intruder sticks until T exceeds a static threshold
    drawn per slip (the packing is the random stream), then slips and the tension falls
    to a fraction of it. Sampled at 2 kHz like series.csv, with the positions."""
    rng = np.random.default_rng(7919 + packing)
    t = np.arange(dt, duration + dt / 2, dt)
    tether = v * (np.where(t < ramp, t * t / (2 * ramp), t - ramp / 2) if ramp > 0 else t)
    x, out, xs = 0.0, [], []
    threshold = rng.uniform(60, 140)
    for xt in tether:
        tension = k * (xt - x)
        if tension > threshold:
            x += (tension - rng.uniform(0.2, 0.5) * threshold) / k
            tension = k * (xt - x)
            threshold = rng.uniform(60, 140)
        out.append(tension)
        xs.append(x)
    return pd.DataFrame(
        {
            "time_s": t,
            "tension_N": out,
            "tether_x_m": 0.1 + tether,
            "intruder_x_m": 0.1 + np.array(xs),
        }
    )


class ToySimulator:
    """The simulator's interface over :func:`toy_drag` (K and a ramp are its deck variables)."""

    setup = "toy"
    settings: dict = {}
    model = "toy"
    ran = 0

    def base_settings(self):
        return {"K": 20000.0, "V": 1.0}

    def drag(self, p, variables):
        return toy_drag(
            p, k=float(variables.get("K", 20000.0)), ramp=float(variables.get("ramp", 0.0))
        )

    def drags(self, jobs):
        return [self.drag(p, v) for p, v in jobs]


def write_recording(
    path, series, chain=(), seed=1, lead=0.12, zero=1.3, noise=0.3, rate=1000.0, positions=False
):
    """A load-cell recording of `series` through the chain effects `chain`: an idle lead-in, a
    zero offset and Gaussian noise; with `positions` the two position channels too."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, lead + float(series["time_s"].iloc[-1]), 1 / rate)
    f = as_recorded(series, np.clip(t - lead, 0, None), 0.0, 0, chain)
    f[t < lead] = 0.0
    df = pd.DataFrame({"time_s": t, "tension_N": zero + f + rng.normal(0, noise, len(t))})
    if positions:
        for c in ("tether_x_m", "intruder_x_m"):
            df[c] = np.interp(np.clip(t - lead, 0, None), series["time_s"], series[c])
    df.to_csv(path, index=False)
    return path


EFFECTS = ["sensor_lowpass", "pulley_friction", "drag_ramp", "chain_compliance"]


def run_toy(path, tmp_path, effects=EFFECTS, positions=True):
    """The diagnosis of the recording at `path` against the toy, its report written to
    tmp_path/report; returns the summary (diagnosis.json)."""
    d = dg.run(
        rec.load(path),
        ToySimulator(),
        seeds=12,
        max_seeds=12,
        effect_names=effects,
        log=lambda *a: None,
        use_positions=positions,
    )
    report.write(d, tmp_path / "report")
    return d.summary


def ramped(t, t0, t_r, shape, v=1.0):
    """The tether's travel after a start at t0: a step (t_r = 0), a uniform acceleration or a
    velocity rising as (1 - cos(pi t / t_r)) / 2, all at speed v after t_r."""
    u = np.clip(t - t0, 0.0, None)
    if t_r == 0:
        return v * u
    if shape == "uniform":
        return np.where(u < t_r, v * u * u / (2 * t_r), v * (u - t_r / 2))
    tc = np.minimum(u, t_r)
    return 0.5 * v * (tc - t_r / math.pi * np.sin(math.pi * tc / t_r)) + v * (u - tc)


def detect_points(points: dict) -> dict:
    """A detectability record ({name: [(value, expected t, packings, calls)]}) at n = 12."""
    return {
        "critical_t": 4.78,
        "n": 12,
        "effects": {
            name: [
                {
                    "value": v,
                    "coordinate": v,
                    "expected_t": t,
                    "power": stats.detection_power(t, 4.78, 12),
                    "packings": k,
                    "calls": c,
                }
                for v, t, k, c in pts
            ]
            for name, pts in points.items()
        },
    }
