"""Each effect's fingerprint: the shift of the features it predicts, tabulated over its prior.

A deck effect's table comes from paired drags (the effect's drag minus the baseline's on the
same packing, common random numbers) on the ensemble's first
:data:`~intruder.diagnosis.ensemble.FINGERPRINT_PACKINGS` packings, at its fingerprint
magnitudes and at the ends of its prior that lie beyond them (:attr:`Effect.prior_edges`: no
fit extrapolates past a simulated magnitude; a drag at an edge that fails is left out of the
table, and said). A chain effect's table comes from the fit packings' baseline drags passed
through the effect at :func:`intruder.diagnosis.fit.chain_coordinates`. Each point of a table
is the mean of the paired differences, kept with the differences themselves (their scatter is
the fit's ``sd_fingerprint``, :func:`intruder.diagnosis.fit.fingerprint_spread`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np

from . import effects as fx
from . import fit, stats
from .ensemble import Ensemble
from .observation import Observation, feature_matrix
from .simulator import CacheError


@dataclass(frozen=True)
class Fingerprints:
    """`tables` {effect: ((u, shift), ...)} in fit coordinates u; `rows` {effect: (paired
    differences behind each point, ...)}; `failed_edges` the priors' edges whose drags failed
    ("effect value"); `seconds` the time it took."""

    tables: Mapping[str, tuple]
    rows: Mapping[str, tuple]
    failed_edges: tuple[str, ...] = ()
    seconds: float = 0.0

    def directions(self) -> dict:
        """{"effect value": shift} for every point of every table: the mismatch test's
        directions (:func:`intruder.diagnosis.stats.mismatch_test`)."""
        return {
            f"{name} {fx.from_coordinate(fx.EFFECTS[name], u):.3g}": shift
            for name, table in self.tables.items()
            for u, shift in table
        }


def deck_jobs(
    effects: Sequence[fx.Effect], base: dict, packings: Sequence[int]
) -> tuple[list, list]:
    """The drags of the deck effects' fingerprints on `packings`: (jobs at the fingerprint
    magnitudes, [(effect, value)] of the priors' edges)."""
    jobs = [
        (p, e.variables(m, base))
        for e in effects
        if e.kind == "deck"
        for m in e.magnitudes
        for p in packings
    ]
    edges = [(e, m) for e in effects for m in e.prior_edges]
    return jobs, edges


def fingerprints(
    sim,
    obs: Observation,
    ensemble: Ensemble,
    X: np.ndarray,
    effects: Sequence[fx.Effect],
    base: dict,
    log: Callable = print,
) -> Fingerprints:
    """The tables of `effects` (module docstring); `X` the members' baseline features
    (:func:`intruder.diagnosis.observation.feature_matrix`), `base` the set-up's K and V."""
    t0 = time.monotonic()
    fp = ensemble.fingerprint_packings
    jobs, edges = deck_jobs(effects, base, fp)
    if jobs:
        log(
            f"diagnose: fingerprints, {len(jobs)} drags, and {len(edges) * len(fp)} at the "
            f"priors' edges (cached after the first time)"
        )
        sim.drags(jobs)
    # the priors' edges: a drag there may fail (a bed that jams under the strongest
    # friction or cohesion); that magnitude is then left out of the table, and said
    reached, failed = {}, []
    for e, m in edges:
        try:
            sim.drags([(p, e.variables(m, base)) for p in fp])
            reached.setdefault(e.name, []).append(m)
        except CacheError as err:
            log(
                f"diagnose: fingerprint of {e.name} at its prior's edge {m:g} failed ({err}); "
                f"its shift there is extrapolated from the inner magnitudes"
            )
            failed.append(f"{e.name} {m:g}")
    fit_packings = ensemble.fit_packings
    base_fp, base_fit = X[: len(fp)], X[: len(fit_packings)]
    tables, rows = {}, {}
    for e in effects:
        if e.kind == "deck":
            points = []
            for m in sorted(list(e.magnitudes) + reached.get(e.name, [])):
                drags = sim.drags([(p, e.variables(m, base)) for p in fp])
                points.append((fx.fit_coordinate(e, m), feature_matrix(obs, drags, fp) - base_fp))
        else:
            points = [
                (
                    u,
                    feature_matrix(
                        obs,
                        ensemble.drags(fit_packings),
                        fit_packings,
                        [(e, fx.from_coordinate(e, u))],
                    )
                    - base_fit,
                )
                for u in fit.chain_coordinates(e)
            ]
        tables[e.name] = tuple((u, stats.colmean(D, axis=0)) for u, D in points)
        rows[e.name] = tuple(D for _, D in points)
    return Fingerprints(
        MappingProxyType(tables), MappingProxyType(rows), tuple(failed), time.monotonic() - t0
    )
