"""The model's baseline ensemble: the set-up's drag, without any effect, on one packing each.

An :class:`Ensemble` holds the baseline drags of its packings 0 .. n-1 (the members the
mismatch test is calibrated on) and of any packing added after them (the claim gate's later
looks); the last :data:`HELDOUT` members are held out: the fit never sees them, the claim gate
judges on them. Every function here returns a new value: an ensemble is never changed in place.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Iterable, Mapping

import pandas as pd

HELDOUT = 4  # the last HELDOUT members are the claim gate's first held-out packings
FINGERPRINT_PACKINGS = 3  # deck effects' fingerprints: paired drags on the first this many


@dataclass(frozen=True)
class Ensemble:
    """`n` members (packings 0 .. n-1) and `series`: the baseline drag of every packing
    simulated so far (the members, and packings numbered after them that the gate added)."""

    n: int
    series: Mapping[int, pd.DataFrame]

    @property
    def packings(self) -> list[int]:
        """The members: the packings the mismatch test is calibrated on."""
        return list(range(self.n))

    @property
    def fit_packings(self) -> list[int]:
        """The members the fit uses: all but the last :data:`HELDOUT`."""
        return self.packings[:-HELDOUT]

    @property
    def heldout(self) -> list[int]:
        """The members held out for the claim gate: the last :data:`HELDOUT`."""
        return self.packings[-HELDOUT:]

    @property
    def fingerprint_packings(self) -> list[int]:
        return self.packings[:FINGERPRINT_PACKINGS]

    def drags(self, packings: Iterable[int]) -> list[pd.DataFrame]:
        return [self.series[p] for p in packings]


def baseline(
    sim,
    packings: Iterable[int],
    have: Ensemble | None = None,
    n: int | None = None,
    log: Callable = print,
) -> Ensemble:
    """The ensemble with the baseline drags of `packings` (simulated by `sim`, or its cache,
    where `have` lacks them), `n` members (default: as many as `have` has, or the packings)."""
    packings = list(packings)
    series = dict(have.series) if have is not None else {}
    need = [p for p in packings if p not in series]
    if need:
        log(f"diagnose: baseline ensemble, packings {need[0]}-{need[-1]}")
        series.update(zip(need, sim.drags([(p, {}) for p in need])))
    if n is None:
        n = have.n if have is not None else len(packings)
    return Ensemble(n, MappingProxyType(series))


def members(sim, n: int, have: Ensemble | None = None, log: Callable = print) -> Ensemble:
    """The ensemble of `n` members, packings 0 .. n-1, reusing `have`'s drags."""
    return baseline(sim, range(n), have, n, log)
