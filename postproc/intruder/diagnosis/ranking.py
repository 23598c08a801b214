"""Each effect fitted to the recording on the fit packings, and the effects ranked.

Every effect of the library is fitted alone (:func:`intruder.diagnosis.fit.fit_single`: its
chi2 minimised over its prior in its fit coordinate, a chain effect refined with the effect
applied exactly to the fit packings' drags), with the uncertainty of the fitted value. The
effects are ranked by the share of the recording's chi2 that each explains on the fit
packings. Variants of one piece of physics (the low-pass's order, the rolling law) do not
compete for the claim: the ranking keeps each physics' best variant, and the others stay beside
it (:attr:`Ranking.variants`) for the claim gate to choose among on the held-out packings.

A value at an edge of the effect's prior is a bound, not a fit (the parameter's ``bound``:
``lower``, the truth may lie above it; ``upper``, below). The variants of the best-ranked physics
whose fit sits at an outer edge (not the effect's absence) are fitted again on their wide range
(:attr:`~intruder.diagnosis.effects.Effect.wide`), a deck effect with paired drags at its ends;
``widened_from`` then names the prior they left. Every fitted value carries its 90 % interval
(:func:`intruder.diagnosis.fit.interval`).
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
from .simulator import CacheError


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
        return next(
            x
            for x in list(self.entries) + [y for f in self.variants.values() for y in f]
            if x["effect"] == effect
        )


def _fit(
    e: fx.Effect,
    obs: Observation,
    ens,
    X: np.ndarray,
    table,
    table_rows,
    mean_fit,
    sd_fit,
    base: dict,
) -> dict:
    """One effect's fit (:func:`intruder.diagnosis.fit.fit_single`) on the fit packings, a chain
    effect refined with the effect applied exactly to their drags."""
    fit_packings = ens.fit_packings
    k = len(fit_packings)
    exact = rows = None
    if e.kind == "chain":

        def rows(v, e=e):
            return feature_matrix(obs, ens.drags(fit_packings), fit_packings, [(e, v)])

        def exact(v, rows=rows):
            return stats.colmean(rows(v), axis=0)

    entry = fit.fit_single(
        e, obs.r, mean_fit, sd_fit, table, exact, table_rows, X[:k], rows, obs.r_err
    )
    entry["parameters"].update(fit.k_chain(e, entry["value"], base["K"]))
    entry["physics"] = e.physics
    entry["parameters"].update({n: {"value": v, "unit": ""} for n, v in e.shape.items()})
    return entry


def widened_table(
    sim, obs: Observation, tested: MismatchTest, e: fx.Effect, base: dict, log
) -> tuple | None:
    """The fingerprint table of `e` over its wide range (:attr:`Effect.wide`): a deck effect's
    table with paired drags at the wide range's ends added (None when one fails), a chain
    effect's tabulated again over it. Returns (table, rows) or None."""
    ens, X, fp = tested.ensemble, tested.X, tested.fingerprints
    wide = e.widened()
    if e.kind == "deck":
        packings = ens.fingerprint_packings
        points = list(zip(fp.tables[e.name], fp.rows[e.name]))
        log(
            f"diagnose: {e.name} fitted at its prior's edge; its fingerprint at "
            f"{', '.join(f'{m:g}' for m in e.wide_edges)}"
        )
        for m in e.wide_edges:
            try:
                drags = sim.drags([(p, e.variables(m, base)) for p in packings])
            except CacheError as err:
                log(f"diagnose: {e.name} at {m:g} failed ({err}); its fit stays on the prior")
                return None
            D = feature_matrix(obs, drags, packings) - X[: len(packings)]
            points.append(((fx.fit_coordinate(e, m), stats.colmean(D, axis=0)), D))
        points.sort(key=lambda x: x[0][0])
        return tuple(t for t, _ in points), tuple(D for _, D in points)
    fit_packings = ens.fit_packings
    base_fit = X[: len(fit_packings)]
    rows = [
        feature_matrix(
            obs, ens.drags(fit_packings), fit_packings, [(e, fx.from_coordinate(wide, u))]
        )
        - base_fit
        for u in fit.chain_coordinates(wide)
    ]
    return (
        tuple((u, stats.colmean(D, axis=0)) for u, D in zip(fit.chain_coordinates(wide), rows)),
        tuple(rows),
    )


def _at_outer_edge(e: fx.Effect, entry: dict) -> bool:
    """Does the fit sit at an end of the prior (a bound) that is not the effect's absence, with
    the wide range reaching beyond it?"""
    par = entry["parameters"].get(e.parameter, {})
    bound = par.get("bound")
    if not bound or not e.wide:
        return False
    lo, hi = fit.prior_coordinates(e)
    if abs(fx.fit_coordinate(e, par["value"])) <= 1e-3 * (hi - lo):  # the effect absent
        return False
    if bound == "lower":  # at the largest values: the wide range must go higher
        return max(e.wide) > max(e.prior)
    return min(e.wide) < min(e.prior)


def rank(
    obs: Observation,
    tested: MismatchTest,
    effects: Sequence[fx.Effect],
    base: dict,
    sim=None,
    log=lambda *a: None,
) -> Ranking:
    """Fit every effect of `effects` on the fit packings of the tested ensemble and rank them
    (module docstring); `base` the set-up's K and V. With `sim`, the variants of the best-ranked
    physics whose fit sits at an outer edge of the prior are fitted again on their wide range (a
    deck effect's drags at its ends added), the value there being a bound, not a fit. The others
    keep their priors: widened, a runner-up at an extreme (a chain 12 times softer than the spring)
    would compete for the claim with a value no lab would take for that effect."""
    ens, X, fp = tested.ensemble, tested.X, tested.fingerprints
    k = len(ens.fit_packings)
    mean_fit, sd = stats.scale(X[:k], obs.floor)
    sd_fit = stats.with_error(sd, obs.r_err)
    by_name = {e.name: e for e in effects}
    fitted = [
        _fit(e, obs, ens, X, fp.tables[e.name], fp.rows[e.name], mean_fit, sd_fit, base)
        for e in effects
    ]
    fitted.sort(key=lambda x: x["explained"], reverse=True)
    if sim is not None and fitted:
        top = fitted[0]["physics"]  # the best-ranked physics: the value the gate would name
        for i, x in enumerate(fitted):
            e = by_name[x["effect"]]
            if x["physics"] != top or not _at_outer_edge(e, x):
                continue
            wide = widened_table(sim, obs, tested, e, base, log)
            if wide is None:
                continue
            again = _fit(e.widened(), obs, ens, X, wide[0], wide[1], mean_fit, sd_fit, base)
            again["parameters"][e.parameter]["widened_from"] = list(e.prior)
            fitted[i] = again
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
            x["variants"] = [
                {"effect": y["effect"], "value": y["value"], "explained": y["explained"]}
                for y in family
            ]
    mean_fit.flags.writeable = False
    return Ranking(tuple(kept), MappingProxyType(variants), mean_fit, sd_fit)
