"""How the model is seen: every simulated drag as the recording was recorded, and the
recording's own features on the same terms.

:func:`observe` fixes, from the recording and the baseline ensemble, what is compared: the
duration (the shortest drag, less 0.02 s of start-detection slack, or the recording if it is
shorter), the drop threshold (5 % of the baseline's median 99th percentile), the features
(the position and spin channels when used), the recording's feature vector, each feature's
resolution and the recording's own measurement sd. :func:`feature_matrix` then turns drags into
rows of the same features, through :func:`intruder.diagnosis.chain.virtual` (the recording's
rate and noise, the measuring-chain effects under test, the same start detection).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from .chain import virtual
from .ensemble import Ensemble
from .features import feature_names, features, resolution
from .recording import Recording


def _frozen(a) -> np.ndarray:
    a = np.array(a, float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Observation:
    """What is compared (module docstring): `names` of the features; `r` the recording's
    values of them; `floor` each one's resolution (the smallest change it can show); `r_err`
    the recording's own measurement sd of each (0 where the ensemble carries it); `t_end` [s]
    the compared duration; `drop_min` [N] the drop threshold; `v` [m/s] the drag rate; how
    the recording was sampled (`rate`, `noise`, `position_noise`, `spin_noise`, the last two
    None when the channel is not compared)."""

    names: tuple[str, ...]
    r: np.ndarray
    floor: np.ndarray
    r_err: np.ndarray
    t_end: float
    drop_min: float
    v: float
    rate: float
    noise: float
    position_noise: dict | None
    spin_noise: float | None

    @property
    def positions(self) -> bool:
        return self.position_noise is not None

    @property
    def spin(self) -> bool:
        return self.spin_noise is not None


def observe(
    recording: Recording, ensemble: Ensemble, v: float, positions: bool, spin: bool
) -> Observation:
    """The terms of the comparison (module docstring); `positions`, `spin`: the channels used
    (:func:`intruder.diagnosis.recording.channels`)."""
    ends = [float(s["time_s"].iloc[-1]) - 0.02 for s in ensemble.series.values()]
    t_end = min(ends + [float(recording.t[-1])])
    drop_min = 0.05 * float(
        np.median([np.percentile(s["tension_N"], 99) for s in ensemble.series.values()])
    )
    names = tuple(feature_names(positions, spin))
    f = features(recording.trace.cut(t_end), drop_min, v)
    r = [f.get(n, np.nan) for n in names]
    floor = [resolution(recording.rate).get(n, 0.0) for n in names]
    # the recording's own measurement sd, which its comparison with the ensemble adds
    r_err = [recording.feature_error.get(n, 0.0) if positions else 0.0 for n in names]
    return Observation(
        names,
        _frozen(r),
        _frozen(floor),
        _frozen(r_err),
        t_end,
        drop_min,
        v,
        recording.rate,
        recording.noise,
        recording.position_noise if positions else None,
        recording.spin_noise if spin else None,
    )


def feature_vector(obs: Observation, series: pd.DataFrame, packing: int, chain=()) -> np.ndarray:
    """One drag's features as the recording's (its noise drawn with the seed 1000 + packing),
    through the measuring-chain effects `chain` [(effect, value), ...]."""
    tr = virtual(
        series,
        obs.rate,
        obs.noise,
        obs.t_end,
        1000 + packing,
        chain,
        obs.position_noise,
        obs.spin_noise,
    )
    f = features(tr, obs.drop_min, obs.v)
    return np.array([f.get(n, np.nan) for n in obs.names], float)


def feature_matrix(
    obs: Observation, series: Sequence[pd.DataFrame], packings: Iterable[int], chain=()
) -> np.ndarray:
    """Rows of :func:`feature_vector`, one per drag (`series[i]` the drag of `packings[i]`)."""
    return np.array([feature_vector(obs, s, p, chain) for s, p in zip(series, packings)])
