"""Each effect fitted to the recording on the fit packings, and the effects ranked.

Every effect of the library is fitted alone (:func:`intruder.diagnosis.fit.fit_single`: its
chi2 minimised over its prior in its fit coordinate, a chain effect refined with the effect
applied exactly to the fit packings' drags), with the uncertainty of the fitted value. The
effects are ranked by the share of the recording's chi2 that each explains on the fit
packings. Variants of one piece of physics (the low-pass's order, the rolling law) do not
compete for the claim: the ranking keeps each physics' best variant, and the others stay beside
it (:attr:`Ranking.variants`) for the claim gate to choose among on the held-out packings.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from . import effects as fx
from . import fit, stats
from .mismatch import MismatchTest
from .observation import Observation, feature_matrix


@dataclass(frozen=True)
class Ranking:
    """`entries`: one per physics, its best variant's fit (:func:`intruder.diagnosis.fit.fit_single`
    with `physics` and, for a physics of several variants, `variants`), best first; `variants`
    {physics: every variant's entry, best first} for the physics of several; `mean_fit` and
    `sd_fit` the fit packings' mean and sd of each feature (the sd with the recording's own
    measurement sd in quadrature)."""
    entries: tuple[dict, ...]
    variants: Mapping[str, tuple[dict, ...]]
    mean_fit: np.ndarray
    sd_fit: np.ndarray

    def entry(self, effect: str) -> dict:
        """The entry of one effect (a variant or a ranked one)."""
        return next(x for x in list(self.entries) + [y for f in self.variants.values() for y in f]
                    if x["effect"] == effect)


def rank(obs: Observation, tested: MismatchTest, effects: Sequence[fx.Effect], base: dict) -> Ranking:
    """Fit every effect of `effects` on the fit packings of the tested ensemble and rank them
    (module docstring); `base` the set-up's K and V."""
    ens, X, fp = tested.ensemble, tested.X, tested.fingerprints
    fit_packings = ens.fit_packings
    k = len(fit_packings)
    mean_fit, sd = stats.scale(X[:k], obs.floor)
    sd_fit = stats.with_error(sd, obs.r_err)
    fitted = []
    for e in effects:
        exact = rows = None
        if e.kind == "chain":
            def rows(v, e=e):
                return feature_matrix(obs, ens.drags(fit_packings), fit_packings, [(e, v)])

            def exact(v, rows=rows):
                return stats.colmean(rows(v), axis=0)
        entry = fit.fit_single(e, obs.r, mean_fit, sd_fit, fp.tables[e.name], exact, fp.rows[e.name], X[:k],
                               rows, obs.r_err)
        entry["parameters"].update(fit.k_chain(e, entry["value"], base["K"]))
        entry["physics"] = e.physics
        entry["parameters"].update({k: {"value": v, "unit": ""} for k, v in e.shape.items()})
        fitted.append(entry)
    fitted.sort(key=lambda x: x["explained"], reverse=True)
    # one entry per piece of physics: its best variant on the fit packings (the low-pass's
    # order is a property of the load cell that the fit picks, not a rival explanation)
    best = {}
    for x in fitted:
        best.setdefault(x["physics"], x)
    kept = [x for x in fitted if best[x["physics"]] is x]
    variants = {}
    for x in kept:
        family = [y for y in fitted if y["physics"] == x["physics"]]
        if len(family) > 1:
            variants[x["physics"]] = tuple(family)
            x["variants"] = [{"effect": y["effect"], "value": y["value"], "explained": y["explained"]}
                             for y in family]
    mean_fit.flags.writeable = False
    return Ranking(tuple(kept), MappingProxyType(variants), mean_fit, sd_fit)
