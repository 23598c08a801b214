"""Is the recording a mismatch, where, and what could this set-up show at all?

:func:`test` calibrates the mismatch test of :func:`intruder.diagnosis.stats.mismatch_test` on
the baseline ensemble (its members' own leave-one-out scatter), with every effect's fingerprint
as a direction, and adds :data:`GROW_STEP` packings while the call is borderline, up to a
budget; at the budget the call goes by its lean. The fingerprints are remade for the grown
ensemble (a chain effect's table is a mean over the fit packings, which grow with it).

:func:`detectability` measures, from the model's drags alone, what the set-up can show: for
every effect and every magnitude of its table, the direction test's expected t for a recording
carrying it (:func:`intruder.diagnosis.stats.expected_direction_t`) with the chance that this
test alone calls it (:func:`intruder.diagnosis.stats.detection_power`), and `calls`: how many
of the table's paired drags the whole test calls a mismatch, each judged as a recording against
the other packings, with the effect's own directions taken from the table's other packings.

:func:`locate` says where the recording differs: the features, and four windows along the drag.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from . import effects as fx
from . import stats
from .ensemble import Ensemble, members
from .fingerprints import Fingerprints, fingerprints
from .observation import Observation, feature_matrix

GROW_STEP = 4  # packings added while the mismatch call is borderline


@dataclass(frozen=True)
class MismatchTest:
    """The mismatch test's outcome: the `ensemble` it was decided on (grown while borderline),
    its members' features `X`, the `fingerprints` made for it, the test's `result`
    (:func:`intruder.diagnosis.stats.mismatch_test`, its verdict the lean where the budget was
    spent: ``borderline_at_budget``) and the `seconds` it took, fingerprints included."""

    ensemble: Ensemble
    X: np.ndarray
    fingerprints: Fingerprints
    result: dict
    seconds: float = 0.0

    @property
    def mismatch(self) -> bool:
        return self.result["verdict"] == "mismatch"

    @property
    def loo(self) -> np.ndarray:
        """The members' leave-one-out sample (:func:`intruder.diagnosis.stats.loo_z`)."""
        return self.result["Zloo"]


def test(
    sim,
    obs: Observation,
    ensemble: Ensemble,
    effects: Sequence[fx.Effect],
    base: dict,
    max_seeds: int,
    log: Callable = print,
) -> MismatchTest:
    """The mismatch test on `ensemble`, growing it while the call is borderline (module
    docstring), up to `max_seeds` members."""
    t0 = time.monotonic()
    while True:
        X = feature_matrix(obs, ensemble.drags(ensemble.packings), ensemble.packings)
        X.flags.writeable = False
        fp = fingerprints(sim, obs, ensemble, X, effects, base, log)
        result = stats.mismatch_test(
            obs.r, X, obs.floor, fp.directions(), names=list(obs.names), x_error=obs.r_err
        )
        log(
            f"diagnose: n = {ensemble.n}, p = {result['p']:.3g} ({result['deciding']}): {result['verdict']}"
        )
        if result["verdict"] != "borderline":
            break
        if ensemble.n >= max_seeds:  # the budget is spent: the call goes by its lean
            log(
                f"diagnose: still borderline at the budget of {max_seeds} packings; "
                f"decided by p against alpha: {result['lean']}"
            )
            result = {**result, "verdict": result["lean"], "borderline_at_budget": True}
            break
        ensemble = members(sim, min(ensemble.n + GROW_STEP, max_seeds), ensemble, log)
    return MismatchTest(ensemble, X, fp, result, time.monotonic() - t0)


def detectability(tested: MismatchTest, obs: Observation) -> dict:
    """What this set-up can show, from the model alone (module docstring): the critical t of
    the direction test, the members' number, and per effect and magnitude of its table
    `value`, `coordinate`, `expected_t`, `power`, `packings` and `calls`."""
    n = tested.result["n"]
    X, fp = tested.X, tested.fingerprints
    directions = fp.directions()
    crit = stats.direction_critical(len(directions), n)
    # the ensemble without packing i and its LOO sample, shared by every effect's drag on i
    rest = {}
    for i in range(max(len(R) for rows in fp.rows.values() for R in rows)):
        Xi = np.delete(X, i, axis=0)
        rest[i] = (Xi, stats.loo_z(Xi, obs.floor))
    effects = {}
    for name, rows in fp.rows.items():
        e = fx.EFFECTS[name]
        effects[name] = []
        for (u, _), R in zip(fp.tables[name], rows):
            et = stats.expected_direction_t(R, tested.result["sd"], tested.loo, n)
            effects[name].append(
                {
                    "value": fx.from_coordinate(e, u),
                    "coordinate": u,
                    "expected_t": et,
                    "power": stats.detection_power(et, crit, n),
                    "packings": len(R),
                    "calls": calls(name, R, rest, X, obs, fp),
                }
            )
    return {"critical_t": crit, "n": n, "effects": effects}


def calls(
    name: str, R: np.ndarray, rest: dict, X: np.ndarray, obs: Observation, fp: Fingerprints
) -> int:
    """How many of the paired drags `R` (rows on the first packings of the ensemble) the
    mismatch test calls a mismatch, each against the ensemble without its packing (`rest`:
    per packing i, those members and their LOO sample), with the effect's directions from the
    table's other packings (no drag judged by its own shift)."""
    n_calls = 0
    for i in range(len(R)):
        dirs = fp.directions()
        for (u, _), Rj in zip(fp.tables[name], fp.rows[name]):
            label = f"{name} {fx.from_coordinate(fx.EFFECTS[name], u):.3g}"
            dirs[label] = stats.colmean(np.delete(np.asarray(Rj, float), i, axis=0), axis=0)
        Xi, Zloo = rest[i]
        t = stats.mismatch_test(
            X[i] + np.asarray(R[i], float), Xi, obs.floor, dirs, names=list(obs.names), Zloo=Zloo
        )
        n_calls += int(t["lean"] == "mismatch")
    return n_calls


def locate(obs: Observation, tested: MismatchTest) -> dict:
    """Where the recording differs: every feature (z, the members' LOO maximum, its p, off or
    not, the recording's value, the ensemble's mean and sd), largest |z| first, and four
    windows along the drag with their features' z and whether any is off."""
    res = tested.result
    where = stats.located(list(obs.names), res["z"], res["Zloo"])
    edges = np.linspace(0, obs.t_end, 5)
    windows = []
    for i in range(4):
        w = [x for x in where if x["feature"].endswith(f"_w{i + 1}")]
        windows.append(
            {
                "window": i + 1,
                "t_from_s": float(edges[i]),
                "t_to_s": float(edges[i + 1]),
                "tether_from_m": float(edges[i] * obs.v),
                "tether_to_m": float(edges[i + 1] * obs.v),
                "features": {x["feature"]: x["z"] for x in w},
                "off": any(x["off"] for x in w),
            }
        )
    feats = sorted(where, key=lambda x: abs(x["z"]), reverse=True)
    for x in feats:
        j = obs.names.index(x["feature"])
        x.update(
            {
                "recording": float(obs.r[j]),
                "ensemble_mean": float(res["mean"][j]),
                "ensemble_sd": float(res["sd"][j]),
            }
        )
    return {"features": feats, "windows": windows}
