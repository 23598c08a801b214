"""Mismatch diagnosis: a load-cell recording against the model of its drag.

    intruder-diagnose RECORDING.csv --out DIR [--setup calibration|parametric]
                      [--set NAME=VALUE ...] [--seeds N] [--max-seeds N] [--jobs J]
                      [--effects a,b,...] [--cache DIR] [--no-positions] [--no-spin]

:class:`Diagnosis.run` is a sequence of stage calls, one module each:

1. :mod:`.simulator` -- the baseline ensemble: the setup's drag on ``--seeds`` packings, cached;
2. :mod:`.chain` -- the recording read and aligned; every simulated drag seen through the same
   measuring chain (rate, noise, start detection, zero);
3. :mod:`.features` -- the signature, with the measuring chain's own statistics (stick
   stiffness, its ratio to the force level, the first loading's shape; K_eff directly when the
   recording has position channels; the intruder's spin when it has the spin channel);
4. :mod:`.stats` -- mismatch or not, calibrated on the ensemble itself (leave-one-out), with
   packings added while the call is borderline (up to ``--max-seeds``); where it differs;
5. :mod:`.fit` -- fingerprints of the effects of :mod:`.effects`, single fits, ranking, pairs;
6. :mod:`.gate` -- the claim gate on held-out packings: a named effect, a pair, or
   ``unidentified``; a narrow call is looked at again on more held-out packings;
7. :mod:`.report` -- diagnosis.json and report.md.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import effects as fx
from . import fit, gate, stats
from . import recording as rec
from .chain import Recording, virtual
from .features import feature_names, features, resolution
from .simulator import CacheError, Simulator, deck_variables
from .. import add_version_option, runs

FINGERPRINT_PACKINGS = 3
HELDOUT = gate.LOOKS[0]  # held-out packings: the last HELDOUT of the ensemble, more if borderline
GROW_STEP = 4        # packings added while the mismatch call is borderline
PAIR_CANDIDATES = 4  # pairs are formed from the best this many single effects
RESERVED = {"setup", "inputs", "out", "packing", "seed", "seed_sizes"}
#: at most this many baseline packings (--seeds, --max-seeds): each is a settle and a drag of
#: the model (about 7 s each on one core for the calibration set-up, docs/diagnose.md), and the
#: effects' runs come on top; 1000 packings are some hours on one core already
MAX_SEEDS = 1000


class Diagnosis:
    def __init__(self, recording: Recording, sim: Simulator, seeds: int = 12, max_seeds: int = 20,
                 effect_names: list[str] | None = None, log=print, use_positions: bool = True,
                 use_spin: bool = True):
        if seeds < FINGERPRINT_PACKINGS + HELDOUT + 1:
            raise ValueError(f"--seeds must be at least {FINGERPRINT_PACKINGS + HELDOUT + 1}, got {seeds}")
        self.rec = recording
        self.sim = sim
        self.n = seeds
        self.max_seeds = max(max_seeds, seeds)
        self.effects = fx.select(effect_names)
        self.log = log
        self.positions = bool(use_positions and recording.has_positions)
        if self.positions and recording.onset_error:
            raise rec.RecordingError(recording.onset_error)
        self.spin = bool(use_spin and recording.has_spin)
        self.names = feature_names(self.positions, self.spin)
        self.base = sim.base_settings()
        self.timing: dict[str, float] = {}
        self.series: dict[int, object] = {}
        self.grown: list[int] = []  # held-out packings added by the gate's later looks

    # --------------------------------------------------------------- helpers
    @property
    def packings(self) -> list[int]:
        return list(range(self.n))

    @property
    def heldout(self) -> list[int]:
        """The last HELDOUT packings of the ensemble and those the gate's later looks added
        (numbered after the ensemble: the mismatch test and the fit never saw them)."""
        return self.packings[-HELDOUT:] + self.grown

    @property
    def fit_packings(self) -> list[int]:
        return self.packings[:-HELDOUT]

    def _vec(self, sim, p: int, chain=()) -> np.ndarray:
        tr = virtual(sim, self.rec.rate, self.rec.noise, self.t_end, 1000 + p, chain,
                     self.rec.position_noise if self.positions else None,
                     self.rec.spin_noise if self.spin else None)
        f = features(tr, self.drop_min, self.base["V"])
        return np.array([f.get(n, np.nan) for n in self.names], float)

    def _matrix(self, packings, chain=(), deck: dict | None = None) -> np.ndarray:
        if deck:
            sims = self.sim.drags([(p, deck) for p in packings])
        else:
            sims = [self.series[p] for p in packings]
        return np.array([self._vec(s, p, chain) for s, p in zip(sims, packings)])

    def _candidate(self, items: list[tuple[fx.Effect, float]]) -> tuple[dict, list]:
        deck, chain = {}, []
        for e, v in items:
            if e.kind == "deck":
                deck.update(e.variables(v, self.base))
            else:
                chain.append((e, v))
        return deck, chain

    # ---------------------------------------------------------------- stages
    def _baseline(self) -> None:
        need = [p for p in self.packings if p not in self.series]
        if need:
            self.log(f"diagnose: baseline ensemble, packings {need[0]}-{need[-1]}")
            for p, s in zip(need, self.sim.drags([(p, {}) for p in need])):
                self.series[p] = s

    def _align(self) -> None:
        """The compared duration (the shortest drag, less 0.02 s of start-detection slack) and
        the drop threshold (5 % of the baseline's median 99th percentile)."""
        ends = [float(s["time_s"].iloc[-1]) - 0.02 for s in self.series.values()]
        self.t_end = min(ends + [float(self.rec.t[-1])])
        self.drop_min = 0.05 * float(np.median([np.percentile(s["tension_N"], 99)
                                                 for s in self.series.values()]))
        rt = self.rec.trace.cut(self.t_end)
        f = features(rt, self.drop_min, self.base["V"])
        self.r = np.array([f.get(n, np.nan) for n in self.names], float)
        self.floor = np.array([resolution(self.rec.rate).get(n, 0.0) for n in self.names])
        # the recording's own measurement sd, which its comparison with the ensemble adds
        self.r_err = np.array([self.rec.feature_error.get(n, 0.0) if self.positions else 0.0
                               for n in self.names])

    def _fingerprints(self) -> None:
        """Shift tables of every effect (deck: paired drags on the fingerprint packings)."""
        t0 = time.monotonic()
        fp = self.packings[:FINGERPRINT_PACKINGS]
        jobs = [(p, e.variables(m, self.base)) for e in self.effects if e.kind == "deck"
                for m in e.magnitudes for p in fp]
        edges = [(e, m) for e in self.effects for m in e.prior_edges]
        if jobs:
            self.log(f"diagnose: fingerprints, {len(jobs)} drags, and {len(edges) * len(fp)} at the "
                     f"priors' edges (cached after the first time)")
            self.sim.drags(jobs)
        # the priors' edges: a drag there may fail (a bed that jams under the strongest
        # friction or cohesion); that magnitude is then left out of the table, and said
        reached = {}
        for e, m in edges:
            try:
                self.sim.drags([(p, e.variables(m, self.base)) for p in fp])
                reached.setdefault(e.name, []).append(m)
            except CacheError as err:
                self.log(f"diagnose: fingerprint of {e.name} at its prior's edge {m:g} failed ({err}); "
                         f"its shift there is extrapolated from the inner magnitudes")
                self.timing.setdefault("fingerprint_edges_failed", []).append(f"{e.name} {m:g}")
        base_fp = self.X[:FINGERPRINT_PACKINGS]
        base_fit = self.X[:len(self.fit_packings)]
        # each point of a table: the mean of the paired differences, kept with the differences
        # themselves (their scatter is the fit's sd_fingerprint, fit.fingerprint_spread)
        self.tables, self.table_rows = {}, {}
        for e in self.effects:
            if e.kind == "deck":
                points = [(fx.fit_coordinate(e, m), self._matrix(fp, deck=e.variables(m, self.base)) - base_fp)
                          for m in sorted(list(e.magnitudes) + reached.get(e.name, []))]
            else:
                points = [(u, self._matrix(self.fit_packings, [(e, fx.from_coordinate(e, u))]) - base_fit)
                          for u in fit.chain_coordinates(e)]
            self.tables[e.name] = [(u, stats.colmean(D, axis=0)) for u, D in points]
            self.table_rows[e.name] = [D for _, D in points]
        self.timing["fingerprints_s"] = time.monotonic() - t0

    def _directions(self) -> dict:
        return {f"{name} {fx.from_coordinate(fx.EFFECTS[name], u):.3g}": shift
                for name, table in self.tables.items() for u, shift in table}

    def _test(self) -> dict:
        """The mismatch test, adding packings while the call is borderline."""
        while True:
            self.X = self._matrix(self.packings)
            if not hasattr(self, "tables"):
                self._fingerprints()
            test = stats.mismatch_test(self.r, self.X, self.floor, self._directions(), names=self.names,
                                       x_error=self.r_err)
            self.log(f"diagnose: n = {self.n}, p = {test['p']:.3g} ({test['deciding']}): {test['verdict']}")
            if test["verdict"] != "borderline":
                return test
            if self.n >= self.max_seeds:  # the budget is spent: the call goes by its lean
                self.log(f"diagnose: still borderline at the budget of {self.max_seeds} packings; "
                         f"decided by p against alpha: {test['lean']}")
                return {**test, "verdict": test["lean"], "borderline_at_budget": True}
            self.n = min(self.n + GROW_STEP, self.max_seeds)
            self._baseline()
            del self.tables  # the fit packings changed: the chain tables follow them

    def _detectability(self, test: dict) -> dict:
        """What this setup can show, from the model alone (no recording in it): for every effect
        and magnitude of its fingerprint table, the direction test's expected t for a recording
        carrying it (:func:`stats.expected_direction_t`) and the chance that the test then calls
        a mismatch (:func:`stats.detection_power`, at the critical t of this test's directions).
        An effect whose power stays low at every magnitude is one a `none` does not rule out.

        The same is measured with the whole test (its three families): each paired drag of the
        table, the effect's drag on one packing, is tested against the other packings as a
        recording would be, the effect's own directions taken from the table's other packings
        (`calls`: how many of them the test calls a mismatch, p < alpha)."""
        n = test["n"]
        crit = stats.direction_critical(len(self._directions()), n)
        # the ensemble without packing i and its LOO sample, shared by every effect's drag on i
        rest = {}
        for i in range(max(len(R) for rows in self.table_rows.values() for R in rows)):
            X = np.delete(self.X, i, axis=0)
            rest[i] = (X, stats.loo_z(X, self.floor))
        effects = {}
        for name, rows in self.table_rows.items():
            e = fx.EFFECTS[name]
            effects[name] = []
            for (u, _), R in zip(self.tables[name], rows):
                et = stats.expected_direction_t(R, test["sd"], test["Zloo"], n)
                effects[name].append({"value": fx.from_coordinate(e, u), "coordinate": u, "expected_t": et,
                                      "power": stats.detection_power(et, crit, n), "packings": len(R),
                                      "calls": self._calls(name, R, rest)})
        return {"critical_t": crit, "n": n, "effects": effects}

    def _calls(self, name: str, R: np.ndarray, rest: dict) -> int:
        """How many of the paired drags `R` (rows on the first packings of the ensemble) the
        mismatch test calls a mismatch, each against the ensemble without its packing (`rest`:
        per packing i, those members and their LOO sample), with the effect's directions from
        the table's other packings (no drag judged by its own shift)."""
        calls = 0
        for i in range(len(R)):
            dirs = self._directions()
            for (u, _), Rj in zip(self.tables[name], self.table_rows[name]):
                label = f"{name} {fx.from_coordinate(fx.EFFECTS[name], u):.3g}"
                dirs[label] = stats.colmean(np.delete(np.asarray(Rj, float), i, axis=0), axis=0)
            X, Zloo = rest[i]
            t = stats.mismatch_test(self.X[i] + np.asarray(R[i], float), X, self.floor, dirs,
                                    names=self.names, Zloo=Zloo)
            calls += int(t["lean"] == "mismatch")
        return calls

    def _rank(self) -> list[dict]:
        k = len(self.fit_packings)
        self.mean_fit, sd = stats.scale(self.X[:k], self.floor)
        self.sd_fit = stats.with_error(sd, self.r_err)
        ranking = []
        for e in self.effects:
            exact = rows = None
            if e.kind == "chain":
                def rows(v, e=e):
                    return self._matrix(self.fit_packings, [(e, v)])

                def exact(v, rows=rows):
                    return stats.colmean(rows(v), axis=0)
            entry = fit.fit_single(e, self.r, self.mean_fit, self.sd_fit, self.tables[e.name], exact,
                                   self.table_rows[e.name], self.X[:k], rows, self.r_err)
            entry["parameters"].update(fit.k_chain(e, entry["value"], self.base["K"]))
            entry["physics"] = e.physics
            entry["parameters"].update({k: {"value": v, "unit": ""} for k, v in e.shape.items()})
            ranking.append(entry)
        ranking.sort(key=lambda x: x["explained"], reverse=True)
        # one entry per piece of physics: its best variant on the fit packings (the low-pass's
        # order is a property of the load cell that the fit picks, not a rival explanation)
        best = {}
        for x in ranking:
            best.setdefault(x["physics"], x)
        kept = [x for x in ranking if best[x["physics"]] is x]
        self.variant_entries = {}
        for x in kept:
            family = [y for y in ranking if y["physics"] == x["physics"]]
            if len(family) > 1:
                self.variant_entries[x["physics"]] = family
                x["variants"] = [{"effect": y["effect"], "value": y["value"], "explained": y["explained"]}
                                 for y in family]
        return kept

    def _pick_variant(self, entry: dict, loo: np.ndarray) -> tuple[dict, np.ndarray]:
        """The variant of `entry`'s physics that the held-out packings support: each variant,
        fitted on the fit packings, is rerun on the held-out ones (chain variants: no drag);
        the fit packings' best variant stands unless its residual there lies outside the null
        spread while another's lies within (:func:`gate.choose_variant`). The fit packings'
        chi2 ranks the variants but cannot veto one: variants of one physics fit the level and
        the spread alike and differ in a feature or two (a 2nd-order filter's drop shape),
        which the residual test is made to see."""
        family = getattr(self, "variant_entries", {}).get(entry.get("physics"))
        if not family:
            return entry, self._heldout([(fx.EFFECTS[entry["effect"]], entry["value"])])
        within, distance, rows = [], [], []
        for y in family:  # the fit packings' order: family[0] is `entry`
            rows.append(self._heldout([(fx.EFFECTS[y["effect"]], y["value"])]))
            within.append(bool(stats.residual_within_null(self.r, rows[-1], self.sd_fit, loo)["within"]))
            distance.append(gate.log_distance(self.r, rows[-1], gate.units(self.sd_fit, loo)))
            self.log(f"diagnose: gate, variant {y['effect']} {y['value']:.3g}: residual within the "
                     f"null spread {'yes' if within[-1] else 'no'}, held-out log distance {distance[-1]:.2f}")
        i = gate.choose_variant(within, distance)
        chosen = family[i]
        chosen["variants"] = entry.get("variants")
        return chosen, rows[i]

    def _pair_mean(self, pair: dict):
        """mean_at(v1, v2) for a pair: chain effects applied exactly to the fit packings' traces,
        deck effects as their interpolated fingerprint shifts."""
        effs = [fx.EFFECTS[n] for n in pair["effects"]]

        def mean_at(v1, v2):
            chain = [(e, v) for e, v in zip(effs, (v1, v2)) if e.kind == "chain"]
            mu = stats.colmean(self._matrix(self.fit_packings, chain)) if chain else self.mean_fit.copy()
            for e, v in zip(effs, (v1, v2)):
                if e.kind == "deck":
                    mu = mu + fit.interp_shift(self.tables[e.name], fx.fit_coordinate(e, v))
            return mu
        return mean_at

    def _before(self) -> np.ndarray:
        """The baseline's features on the held-out packings."""
        rows = self.X[-HELDOUT:]
        if self.grown:
            rows = np.vstack([rows, self._matrix(self.grown)])
        return rows

    def _grow_heldout(self) -> None:
        """The gate's next look: held-out packings up to the next of :data:`gate.LOOKS`, numbered
        after every packing used so far, with their baseline drags."""
        h = len(self.heldout)
        nxt = next(n for n in gate.LOOKS if n > h)
        first = self.n + len(self.grown)
        new = list(range(first, first + nxt - h))
        self.log(f"diagnose: gate borderline on {h} held-out packings; adding packings {new[0]}-{new[-1]}")
        for p, s in zip(new, self.sim.drags([(p, {}) for p in new])):
            self.series[p] = s
        self.grown += new

    def _heldout(self, items) -> np.ndarray:
        deck, chain = self._candidate(items)
        return self._matrix(self.heldout, chain, deck)

    def _gate(self, ranking: list[dict], loo: np.ndarray) -> dict:
        """The claim gate, judged at the looks of :data:`gate.LOOKS`: a narrowly failed call on
        the first look's held-out packings is judged again with more (:func:`gate.borderline`)."""
        t0 = time.monotonic()
        looks = []
        while True:
            out = self._look(ranking, loo)
            s = out["single"]
            looks.append({"heldout": self.heldout, "outcome": out["outcome"], "effect": s["effect"],
                          "t": s["improvement"]["t"], "critical": s["improvement"]["critical"],
                          "margin": s["margin"]["ratio"], "margin_t": s["margin"].get("t"),
                          "margin_position": s["margin"]["position"],
                          "residual_p": s["residual"]["p_bonferroni"]})
            last = len(self.heldout) >= gate.LOOKS[-1]
            narrow = out["outcome"] == "unidentified" and (
                gate.borderline(s) or (out["pair"] is not None and gate.borderline(out["pair"])))
            if last or not narrow:
                if narrow:
                    self.log(f"diagnose: gate still borderline at the budget of {gate.LOOKS[-1]} held-out packings")
                break
            self._grow_heldout()
        out["looks"] = looks
        self.timing["gate_s"] = time.monotonic() - t0
        return out

    def _look(self, ranking: list[dict], loo: np.ndarray) -> dict:
        """One look of the gate on the present held-out packings."""
        before = self._before()
        best, runner = ranking[0], (ranking[1] if len(ranking) > 1 else None)
        self.log(f"diagnose: gate, {best['effect']} rerun on held-out packings {self.heldout}")
        best, after = self._pick_variant(best, loo)
        self.after = {best["effect"]: after}
        run_rows = None
        if runner is not None and runner["explained"] > 0:
            self.log(f"diagnose: gate, runner-up {runner['effect']} rerun on the held-out packings")
            runner, run_rows = self._pick_variant(runner, loo)
            self.after[runner["effect"]] = run_rows
            # the held-out packings arbitrate between the two: the fit packings ranked them,
            # the packings the fit never saw decide which one is the candidate
            u = gate.units(self.sd_fit, loo)
            if gate.log_distance(self.r, run_rows, u) < gate.log_distance(self.r, after, u):
                best, runner, after, run_rows = runner, best, run_rows, after
        single = gate.judge(self.r, self.sd_fit, before, after, run_rows, loo)
        single["effect"], single["value"] = best["effect"], best["value"]
        single["margin"]["runner_up"] = runner["effect"] if run_rows is not None else None
        out = {"single": single, "pairs": [], "pair": None}
        if gate.needs_pair(single):
            cands = [fx.EFFECTS[x["effect"]] for x in ranking[:PAIR_CANDIDATES] if x["explained"] > 0]
            pairs = fit.fit_pairs(cands, self.r, self.mean_fit, self.sd_fit, self.tables)
            if pairs:
                pairs[0] = fit.refine_pair(pairs[0], self.r, self.sd_fit, self._pair_mean(pairs[0]))
            out["pairs"] = pairs[:5]
            if pairs:
                pb = pairs[0]
                self.log(f"diagnose: gate, pair {' + '.join(pb['effects'])} rerun on the held-out packings")
                rows = self._heldout([(fx.EFFECTS[n], v) for n, v in zip(pb["effects"], pb["values"])])
                label = "+".join(pb["effects"])
                self.after[label] = rows
                pj = gate.judge(self.r, self.sd_fit, before, rows, after, loo)
                pj["effects"], pj["values"] = pb["effects"], pb["values"]
                out["pair"] = pj
        out["outcome"] = gate.outcome(single, out["pair"])
        return out

    def _quality(self, rows: np.ndarray) -> dict:
        """The recording against held-out drags: chi2 and max |z| with the fit packings' sd, and
        the features beyond every baseline member's LOO |z| of that feature."""
        mean = stats.colmean(rows, axis=0)
        z = np.nan_to_num((self.r - mean) / self.sd_fit)
        loo_max = np.nanmax(np.abs(self.test_result["Zloo"]), axis=0)
        return {"chi2": float(z @ z), "max_abs_t": float(np.max(np.abs(z))),
                "features_off": int(np.sum(np.abs(z) > loo_max)), "packings": self.heldout}

    # -------------------------------------------------------------------- run
    def run(self) -> dict:
        t0 = time.monotonic()
        self._baseline()
        self._align()
        test = self._test()
        self.test_result = test
        self.timing["baseline_s"] = time.monotonic() - t0
        loo = test["Zloo"]
        where = stats.located(self.names, test["z"], loo)
        detect = self._detectability(test)
        result = {
            "recording": str(self.rec.path), "setup": self.sim.setup, "settings": self.sim.settings,
            "model_hash": self.sim.model, "start_s": self.rec.start, "zero_N": self.rec.zero,
            "noise_N": self.rec.noise, "rate_hz": self.rec.rate, "compared_duration_s": self.t_end,
            "positions_used": self.positions, "spin_used": self.spin, "features": self.names,
            "tether_onset_s": self.rec.onset if self.positions else None,
            "measurement_sd": {n: float(e) for n, e in zip(self.names, self.r_err) if e > 0},
            "ensemble": {"packings": self.packings, "n": self.n, "heldout": self.heldout},
            "test": {k: v for k, v in test.items() if k not in ("z", "mean", "sd", "Zloo")},
            "mismatch": test["verdict"] == "mismatch",
            "detectability": detect,
            "located": self._locate(where),
            "ranking": [], "diagnosis": "none", "fitted": {}, "gate": None,
            "fit_before": None, "fit_after": None, "candidates": [],
        }
        if result["mismatch"]:
            ranking = self._rank()
            result["ranking"] = ranking
            shown = gate.shown(detect)
            for x in ranking:
                x["shown"] = shown is None or x["physics"] in shown
            candidates = [x for x in ranking if x["shown"]]
            if candidates and candidates[0]["explained"] > 0:
                g = self._gate(candidates, loo)
            else:
                self.log("diagnose: no effect this setup shows explains the mismatch")
                g = {"outcome": "unidentified", "single": None, "pair": None, "pairs": [], "looks": [],
                     "reason": "no effect the setup shows explains the mismatch"}
            result["gate"] = g
            result["ensemble"]["heldout"] = self.heldout
            result["fit_before"] = self._quality(self._before())
            best = None if g["single"] is None else next(
                x for x in ranking + [y for f in self.variant_entries.values() for y in f]
                if x["effect"] == g["single"]["effect"])
            if g["outcome"] == "single":
                result["diagnosis"] = best["physics"]
                result["variant"] = best["effect"]
                result["fitted"] = best["parameters"]
                result["fit_after"] = self._quality(self.after[best["effect"]])
            elif g["outcome"] == "pair":
                pj = g["pair"]
                result["diagnosis"] = "+".join(fx.EFFECTS[n].physics for n in pj["effects"])
                result["variant"] = "+".join(pj["effects"])
                result["fitted"] = {f"{fx.EFFECTS[n].physics}.{fx.EFFECTS[n].parameter or 'on'}": {
                    "value": v, "unit": fx.EFFECTS[n].unit} for n, v in zip(pj["effects"], pj["values"])}
                for n in pj["effects"]:
                    result["fitted"].update({f"{fx.EFFECTS[n].physics}.{k}": {"value": v, "unit": ""}
                                             for k, v in fx.EFFECTS[n].shape.items()})
                result["fit_after"] = self._quality(self.after["+".join(pj["effects"])])
            else:
                result["diagnosis"] = "unidentified"
                result["fit_after"] = None if best is None else self._quality(self.after[best["effect"]])
                result["candidates"] = [{"effect": x["physics"], "variant": x["effect"], "value": x["value"],
                                         "explained": x["explained"]} for x in ranking[:4]]
        self.timing["total_s"] = time.monotonic() - t0
        result["timing"] = self.timing
        result["simulations_run"] = self.sim.ran
        return result

    def _locate(self, where: list[dict]) -> dict:
        edges = np.linspace(0, self.t_end, 5)
        v = self.base["V"]
        windows = []
        for i in range(4):
            w = [x for x in where if x["feature"].endswith(f"_w{i + 1}")]
            windows.append({"window": i + 1, "t_from_s": float(edges[i]), "t_to_s": float(edges[i + 1]),
                            "tether_from_m": float(edges[i] * v), "tether_to_m": float(edges[i + 1] * v),
                            "features": {x["feature"]: x["z"] for x in w},
                            "off": any(x["off"] for x in w)})
        feats = sorted(where, key=lambda x: abs(x["z"]), reverse=True)
        for x in feats:
            j = self.names.index(x["feature"])
            x.update({"recording": float(self.r[j]), "ensemble_mean": float(self.test_result["mean"][j]),
                      "ensemble_sd": float(self.test_result["sd"][j])})
        return {"features": feats, "windows": windows}


# ------------------------------------------------------------------------ CLI

class UsageError(ValueError):
    """A bad argument: the message names it (exit status 2, before any simulation)."""


def parse_settings(items: list[str], known: set[str], setup: str = "calibration",
                   inputs: Path | None = None) -> dict:
    """--set NAME=VALUE pairs: NAME a deck variable, VALUE a number within the deck's own bounds
    (``error unless_numbers``), or a word for a variable that takes words (cable yes|no, a
    rolling law); canonical strings so that the cache key does not depend on how a number
    was typed."""
    defaults = runs.deck_variables(inputs, setup)
    rules = runs.deck_rules(inputs, setup)
    out = {}
    for it in items or []:
        if "=" not in it:
            raise UsageError(f"--set {it!r}: expected NAME=VALUE")
        k, v = (s.strip() for s in it.split("=", 1))
        if k in RESERVED:
            raise UsageError(f"--set {k}: set by the diagnosis itself, not settable")
        if k not in known:
            raise UsageError(f"--set {k}: not a variable of the decks; known: {', '.join(sorted(known - RESERVED))}")
        if k in out:
            raise UsageError(f"--set {k}: given twice")
        if runs.parse_number(defaults.get(k, "0")) is None:  # a variable that takes a word
            words = word_choices(k, defaults.get(k), inputs)
            if words and v not in words:
                raise UsageError(f"--set {k}={v}: {k} must be {' or '.join(words)}")
            if not v or any(c.isspace() for c in v):
                raise UsageError(f"--set {k}={v!r}: a word without blanks is expected")
            out[k] = v
            continue
        for deck, rule in rules.get(k, []) or [("", k)]:
            why = runs.rule_violation(rule, v)
            if why:
                raise UsageError(f"--set {k}={v}: {k} {why}" + (f" ({deck.rstrip(':')})" if deck else ""))
        out[k] = format(float(v), ".12g")
    limits = runs.drag_limits(setup, out, inputs)
    for k, bound, what in (("V", "V_max", "moves the tether more than 0.1 of the smallest grain "
                            "diameter per timestep"),
                           ("K", "K_max", "gives the intruder a period on the spring under 10 timesteps")):
        if k in out and limits and float(out[k]) > limits[bound]:
            raise UsageError(f"--set {k}={out[k]}: {what} (dt = {limits['dt']:.3g} s): {k} must be "
                             f"<= {limits[bound]:.4g}")
    return out


def word_choices(name: str, default: str | None, inputs: Path | None = None) -> list[str]:
    """The words a word-valued deck variable takes: those of its ``error unless_in`` check, or
    yes and no for a yes/no switch; [] when any word goes."""
    for f in sorted(Path(inputs or runs.find_inputs()).glob("*.in")):
        for line in runs.deck_lines(f):
            w = line.split()
            if w[:2] == ["error", "unless_in"] and len(w) > 3 and w[2] == "${" + name + "}":
                return line.split('"')[1].split()
    return ["yes", "no"] if default in ("yes", "no") else []


def check_out(out: Path, option: str = "--out") -> None:
    if out.exists() and not out.is_dir():
        raise UsageError(f"{option} {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UsageError(f"{option} {out}: not writable ({e.strerror or e})") from None


def expected_peak(sim: Simulator) -> float:
    """The tension scale a recording must be near, without running anything: the cached
    first baseline drag's 99th percentile, or else 40 times the overburden force on the
    intruder's cross-section (measured: calibration p99 ~ 100 N at sigma A ~ 1 N; the
    recording is refused only beyond a factor 100)."""
    s = sim.drag_folder(0, {}) / "series.csv"
    if (sim.drag_folder(0, {}) / "meta.json").exists() and s.exists():
        try:
            import pandas as pd
            return float(np.percentile(pd.read_csv(s, usecols=["tension_N"])["tension_N"], 99))
        except (ValueError, OSError):
            pass
    sigma, d = (2100.0, 0.025) if sim.setup == "calibration" else (8000.0, 0.010)
    return 40.0 * sigma * math.pi * d * d / 4


def diagnose(recording_path: Path, out: Path, setup: str = "calibration", settings: dict | None = None,
             seeds: int = 12, jobs: int = 1, effect_names: list[str] | None = None,
             cache: Path | None = None, log=print, max_seeds: int = 20, use_positions: bool = True,
             sim: Simulator | None = None, use_spin: bool = True) -> dict:
    from . import report
    sim = sim or Simulator(cache or runs.REPO / "runs" / "diagnose-cache", setup, settings, jobs, log)
    recording = Recording(recording_path, expected_peak(sim))
    d = Diagnosis(recording, sim, seeds, max_seeds, effect_names, log, use_positions, use_spin)
    result = d.run()
    out.mkdir(parents=True, exist_ok=True)
    report.write(d, result, out)
    return result


def _terminate(signum, frame):
    """SIGTERM/SIGINT: end the LIGGGHTS children (their runs are left unfinished, so the cache
    reruns them), then unwind with KeyboardInterrupt. The runs go in worker threads, which a
    signal does not interrupt: their children are ended here, so the threads return."""
    kids = subprocess.run(["pgrep", "-P", str(os.getpid())], capture_output=True, text=True).stdout.split()
    for pid in kids:
        try:
            os.killpg(int(pid), signal.SIGTERM) if os.getpgid(int(pid)) == int(pid) else os.kill(int(pid), signal.SIGTERM)
        except (ProcessLookupError, PermissionError):
            pass
    raise KeyboardInterrupt(f"signal {signum}")


def _progress(*args) -> None:
    """The diagnosis's progress lines, on stderr (the result line goes to stdout)."""
    print(*args, file=sys.stderr, flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="intruder-diagnose", description=__doc__.splitlines()[0],
                                epilog="The recording's format and the method: docs/diagnose.md.")
    add_version_option(p)
    p.add_argument("recording", type=Path, help="the load-cell recording, CSV: time_s, tension_N "
                   "[, tether_x_m, intruder_x_m] [, intruder_wy_rad_s]")
    p.add_argument("--out", type=Path, required=True,
                   help="folder for diagnosis.json, report.md and the figures")
    p.add_argument("--setup", choices=["calibration", "parametric"], default="calibration",
                   help="the model's set-up of the recorded drag (default calibration: the box)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a deck variable of the recorded drag (repeatable; e.g. --set K=20000)")
    p.add_argument("--seeds", type=int, default=12, help="baseline packings to start with (default 12)")
    p.add_argument("--max-seeds", type=int, default=20,
                   help="packings the ensemble may grow to while the call is borderline (default 20)")
    p.add_argument("--jobs", type=int, default=1, help="LIGGGHTS runs at once (default 1)")
    p.add_argument("--effects", help="comma-separated subset of: " + ",".join(fx.EFFECTS)
                   + " (a family name selects its variants: sensor_lowpass both orders)")
    p.add_argument("--cache", type=Path, help="the model runs' cache, shared between diagnoses "
                   "(default: runs/diagnose-cache of the checkout, or of the working folder)")
    p.add_argument("--no-positions", action="store_true",
                   help="ignore tether_x_m/intruder_x_m even when the recording has them")
    p.add_argument("--no-spin", action="store_true",
                   help="ignore intruder_wy_rad_s even when the recording has it")
    a = p.parse_args(argv)
    # an inherited SIG_IGN (nohup, a script's background job) stays ignored
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        if signal.getsignal(sig) != signal.SIG_IGN:
            signal.signal(sig, _terminate)
    try:
        # every argument is checked before the first LIGGGHTS run
        if a.jobs < 1:
            raise UsageError(f"--jobs {a.jobs}: must be at least 1")
        least = FINGERPRINT_PACKINGS + HELDOUT + 1
        if a.seeds < least:
            raise UsageError(f"--seeds {a.seeds}: must be at least {least}")
        if a.seeds > MAX_SEEDS or a.max_seeds > MAX_SEEDS:
            raise UsageError(f"--seeds {a.seeds}, --max-seeds {a.max_seeds}: at most {MAX_SEEDS} packings "
                             "(each is a settle and a drag of the model, the effects' runs on top)")
        if a.max_seeds < a.seeds:
            raise UsageError(f"--max-seeds {a.max_seeds}: must be at least --seeds ({a.seeds})")
        names = [n.strip() for n in a.effects.split(",")] if a.effects is not None else None
        if names is not None and not any(names):
            raise UsageError(f"--effects {a.effects!r}: names no effect; leave --effects out for all of "
                             f"them, or name some of: {', '.join(fx.EFFECTS)}")
        unknown = [n for n in names or [] if n not in fx.EFFECTS]
        if unknown:
            raise UsageError(f"--effects: unknown effect(s) {', '.join(unknown)}; known: {', '.join(fx.EFFECTS)}")
        settings = parse_settings(a.set, deck_variables(), a.setup)
        check_out(a.out)
        if a.cache is not None:
            check_out(a.cache, "--cache")
        try:
            runs.find_driver()
        except FileNotFoundError as e:
            raise UsageError(str(e)) from None
        sim = Simulator(a.cache or runs.REPO / "runs" / "diagnose-cache", a.setup, settings, a.jobs,
                        log=_progress)
        # the recording, its scale and its drag start, before any simulation
        Recording(a.recording, expected_peak(sim))
        result = diagnose(a.recording, a.out, a.setup, settings, a.seeds, a.jobs, names,
                          log=_progress, max_seeds=a.max_seeds, use_positions=not a.no_positions,
                          sim=sim, use_spin=not a.no_spin)
    except (UsageError, rec.RecordingError) as e:
        print(f"intruder-diagnose: {e}", file=sys.stderr)
        return 2
    except CacheError as e:
        print(f"intruder-diagnose: a model run failed: {e}", file=sys.stderr)
        return 1
    except runs.RunFileError as e:  # a cache or report file that cannot be written or read
        print(f"intruder-diagnose: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"intruder-diagnose: {runs.write_error(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:
        print(f"intruder-diagnose: interrupted ({e or 'SIGINT'}); the cache keeps every finished run",
              file=sys.stderr)
        return 130
    print(f"intruder-diagnose: mismatch {result['mismatch']}, diagnosis {result['diagnosis']}; "
          f"{a.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
