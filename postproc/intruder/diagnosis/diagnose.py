"""Mismatch diagnosis: a load-cell recording against the model of its drag.

    intruder-diagnose RECORDING.csv --out DIR [--setup calibration|parametric]
                      [--set NAME=VALUE ...] [--seeds N] [--jobs J] [--effects a,b,...]
                      [--cache DIR]

Stages (each a function, each tested):

1. Baseline ensemble (:class:`Simulator`): the setup's drag on ``--seeds``
   packings, cached on disk (a second diagnosis of the same setup reuses it).
2. Measurement model: every simulated trace is seen as the recording was
   (:func:`as_recorded`): zero at the drag start, sampled at the recording's
   times, with the recording's noise level added. The recording's start is
   found by :func:`intruder.diagnosis.recording.detect_start` and its load-cell zero is
   the median of its samples before the start.
3. Signature (:func:`features`): the trace statistics of
   :mod:`intruder.signature` plus the mean and 90th percentile of the tension
   and the drop count in four equal windows of the drag, the rise time to the
   first peak and the median duration of the drops. The recording's feature
   is compared with the ensemble's spread: t = (r - mean) / (sd sqrt(1 + 1/n)).
4. Mismatch and location: a feature is off when |t| exceeds the two-sided
   Student-t quantile at (alpha/2) / F (Bonferroni over the F features,
   alpha = 0.05; n - 1 degrees of freedom). An effect's direction is off when
   the recording's standardised features, projected on the effect's predicted
   shift (its fingerprint), lie beyond the one-sided t quantile at
   (alpha/2) / D of the members' projections (:func:`directional`; D
   directions): a matched filter that adds up many small coherent shifts. The
   recording mismatches when either test fires; with the null hypothesis true,
   fewer than 5 % of recordings are called mismatched. Windows are located
   through their window features.
5. Hypotheses (:mod:`intruder.effects`): each effect's fingerprint is the
   paired change of every feature between the effect at its fingerprint
   magnitudes and the baseline, on the first ``FINGERPRINT_PACKINGS`` packings
   (common random numbers: the packing-to-packing noise cancels in the
   difference); chain effects are evaluated exactly at any value.
6. Rank and fit: for each effect, the value minimising chi2 = sum over the
   features of ((r - mean(value)) / sd)^2 is found on the prior range
   (mean(value) = baseline mean + fingerprint change, interpolated linearly in
   the effect's fit coordinate); ``explained`` = 1 - chi2(fit) / chi2(absent).
   The uncertainty is the half-width of chi2 <= chi2_min + delta, delta = 1
   times the reduced chi2 of the best fit when that exceeds 1 (features are
   correlated: it is indicative, not a confidence interval). The best effect is rerun at the fitted
   value on the packings not used for the fingerprints and the recording is
   compared with those drags (``fit_after``) and with the baseline drags of
   the same packings (``fit_before``).

When no feature is off, the diagnosis is ``none`` and nothing is fitted.
"""
from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import json
import math
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from . import effects as fx
from . import recording as rec
from .. import runs
from .signature import find_drops, signature

ALPHA = 0.05
FINGERPRINT_PACKINGS = 3
HELDOUT_MAX = 4  # the fitted effect is rerun on at most this many held-out packings
N_WINDOWS = 4
BASE_FEATURES = ["mean", "p10", "p50", "p90", "p99", "drop_rate_hz", "drop_mean", "drop_median",
                 "drop_p90", "wait_median", "loading_slope", "first_peak", "first_peak_time",
                 "peak_trend", "power_0_10", "power_10_50", "power_50_200"]
WINDOW_FEATURES = [f"{q}_w{i + 1}" for i in range(N_WINDOWS) for q in ("mean", "p90", "drops")]
FEATURES = BASE_FEATURES + ["rise_time", "drop_duration", "min"] + WINDOW_FEATURES

# drag-stage variables of every diagnosis drag: no force chains (not used, and they cost);
# the out-of-bed stop relaxed, because under the calibration's 0.13 m of grains an intruder can
# surface (the segregation the paper reports) and a recording would show that, not stop
DRAG_DEFAULTS = {"chains_every": 1000000, "out_of_bed": -20}


# ---------------------------------------------------------------- signature

def features(t: np.ndarray, f: np.ndarray, drop_min: float) -> dict:
    """The signature of a trace that starts at t = 0 (the drag start)."""
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    out = {k: v for k, v in signature(t, f, drop_min).items() if k in BASE_FEATURES}
    drops = find_drops(t, f, drop_min)
    out["drop_duration"] = float(np.median([t[q] - t[p] for p, q in drops])) if drops else 0.0
    # the lowest tension after the first slip (a slack wire reads 0; the initial rise is excluded)
    after = f[drops[0][1]:] if drops else f
    out["min"] = float(np.percentile(after, 1))
    # rise: first time the trace reaches half of its first drop's peak (or of p90 without drops)
    target = 0.5 * (f[drops[0][0]] if drops else np.percentile(f, 90))
    above = np.flatnonzero(f >= target)
    out["rise_time"] = float(t[above[0]]) if len(above) else np.nan
    edges = np.linspace(t[0], t[-1], N_WINDOWS + 1)
    for i in range(N_WINDOWS):
        m = (t >= edges[i]) & (t <= edges[i + 1])
        out[f"mean_w{i + 1}"] = float(f[m].mean())
        out[f"p90_w{i + 1}"] = float(np.percentile(f[m], 90))
        out[f"drops_w{i + 1}"] = float(sum(1 for p, _ in drops if edges[i] <= t[p] < edges[i + 1]))
    return out


def critical_t(n_ensemble: int, n_features: int, alpha: float = ALPHA / 2) -> float:
    """Two-sided Student-t quantile at alpha / n_features (Bonferroni). The feature test
    gets half of ALPHA, the directional test of :func:`directional` the other half."""
    from scipy import stats
    return float(stats.t.ppf(1 - alpha / (2 * n_features), n_ensemble - 1))


def directional(z_record: np.ndarray, z_members: np.ndarray, directions: dict,
                alpha: float = ALPHA / 2) -> list[dict]:
    """Matched-filter tests: is the recording displaced along an effect's predicted shift?

    z_record: the recording's standardised features (F - mean) / sd; z_members: the same for
    each ensemble member (rows); directions: {label: predicted standardised shift}. The
    projection of the recording on the unit direction is compared with the spread of the
    members' projections, which carries the features' correlations: t = p_r / (sd(p_m)
    sqrt(1 + 1/n)) ~ Student t with n - 1 degrees of freedom under the null. One-sided (the
    effect's sign is known), Bonferroni over the directions."""
    from scipy import stats
    n = len(z_members)
    out = []
    labels = [k for k, d in directions.items() if np.linalg.norm(np.nan_to_num(d)) > 0]
    if not labels or n < 3:
        return out
    crit = float(stats.t.ppf(1 - alpha / len(labels), n - 1))
    for k in labels:
        d = np.nan_to_num(np.asarray(directions[k], float))
        d = d / np.linalg.norm(d)
        pm = np.nan_to_num(z_members) @ d
        spread = float(np.std(pm, ddof=1)) * math.sqrt(1 + 1 / n)
        t = float(np.nan_to_num(z_record) @ d) / spread if spread > 0 else 0.0
        out.append({"direction": k, "t": t, "critical": crit, "off": bool(t > crit),
                    "p_value": float(min(1.0, stats.t.sf(t, n - 1) * len(labels)))})
    return sorted(out, key=lambda r: r["t"], reverse=True)


TIME_FEATURES = {"drop_duration", "first_peak_time", "rise_time", "wait_median"}
COUNT_FEATURES = {f"drops_w{i + 1}" for i in range(N_WINDOWS)}


def resolution(rate_hz: float) -> dict:
    """The smallest change a feature can show: one sample for times, one for counts. The
    ensemble sd is not allowed below it (an ensemble whose drops all last one sample
    has no spread, yet a recording one sample longer is not 'infinitely' off)."""
    return {**{n: 1.0 / rate_hz for n in TIME_FEATURES}, **{n: 1.0 for n in COUNT_FEATURES}}


def compare(record: dict, ensemble: pd.DataFrame, feature_names=FEATURES,
            floor: dict | None = None) -> pd.DataFrame:
    """Per feature: recording, ensemble mean and sd, t, and whether it is off."""
    rows = []
    n = len(ensemble)
    for name in feature_names:
        r = record.get(name, np.nan)
        vals = ensemble[name].to_numpy(float)
        vals = vals[np.isfinite(vals)]
        if not np.isfinite(r) or len(vals) < 3:
            continue
        sd = float(np.std(vals, ddof=1))
        mean = float(vals.mean())
        sd = max(sd, (floor or {}).get(name, 0.0), abs(mean) * 1e-3, 1e-12)
        rows.append({"feature": name, "recording": r, "mean": mean, "sd": sd,
                     "t": (r - mean) / (sd * math.sqrt(1 + 1 / len(vals))), "n": len(vals)})
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    crit = critical_t(max(n, 3), len(df))
    df["critical"] = crit
    df["off"] = df["t"].abs() > crit
    from scipy import stats
    df["p_value"] = np.minimum(1.0, 2 * stats.t.sf(df["t"].abs(), df["n"] - 1) * len(df))
    return df.sort_values("t", key=np.abs, ascending=False).reset_index(drop=True)


# ---------------------------------------------------------- measurement model

def as_recorded(sim: pd.DataFrame, times: np.ndarray, noise_sd: float, seed: int,
                effect: fx.Effect | None = None, value: float | None = None) -> np.ndarray:
    """A simulated trace as the load cell would have recorded it at `times` (s after the start)."""
    t = np.concatenate([[0.0], sim["time_s"].to_numpy(float)])
    f = np.concatenate([[0.0], sim["tension_N"].to_numpy(float)])
    if effect is not None and effect.kind == "chain":
        f = effect.apply(t, f, value)
    seen = np.interp(times, t, f)
    if noise_sd > 0:
        seen = seen + np.random.default_rng(seed).normal(0.0, noise_sd, len(times))
    return seen


class Recording:
    """A recording read, validated and aligned: times from the drag start, zeroed tension."""

    def __init__(self, path: Path, expected_peak: float | None = None):
        self.path = Path(path)
        df = rec.read_recording(path, expected_peak)
        t = df["time_s"].to_numpy(float)
        f = df["tension_N"].to_numpy(float)
        self.start = rec.detect_start(t, f)
        before = t < self.start
        if before.sum() < 10:
            raise rec.RecordingError(f"{path}: fewer than 10 samples before the drag start at "
                                     f"{self.start:.4f} s; the noise and zero cannot be measured")
        self.zero = float(np.median(f[before]))
        self.noise = 1.4826 * float(np.median(np.abs(f[before] - self.zero)))
        keep = t >= self.start
        self.t = t[keep] - self.start
        self.f = f[keep] - self.zero
        self.rate = 1.0 / float(np.median(np.diff(t)))


# ----------------------------------------------------------------- simulator

def _key(d: dict) -> str:
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:12]


def _value_name(v: float) -> str:
    return "inf" if not np.isfinite(v) else f"{v:.6g}"


class Simulator:
    """Settles and drags of one setup, cached in `cache`/<setup key>/."""

    def __init__(self, cache: Path, setup: str = "calibration", settings: dict | None = None,
                 jobs: int = 1, log=print):
        self.setup = setup
        self.settings = dict(settings or {})
        self.root = Path(cache) / f"{setup}-{_key({'setup': setup, **self.settings})}"
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / "setup.json").write_text(json.dumps({"setup": setup, "settings": self.settings},
                                                         indent=1))
        self.jobs = jobs
        self.log = log
        self.ran = 0  # LIGGGHTS runs started by this object (0: everything came from the cache)
        self._retried: set[str] = set()

    def _done(self, folder: Path) -> bool:
        m = folder / "meta.json"
        return m.exists() and json.loads(m.read_text()).get("status") == "ok"

    def _failed(self, folder: Path) -> str | None:
        m = folder / "meta.json"
        if not m.exists():
            return None
        meta = json.loads(m.read_text())
        return meta.get("error") if meta.get("status") == "failed" else None

    @contextlib.contextmanager
    def _locked(self, folder: Path):
        """One process at a time per run folder (diagnoses and proofs may share a cache)."""
        folder.parent.mkdir(parents=True, exist_ok=True)
        with open(folder.parent / f".{folder.name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def packing(self, p: int) -> Path:
        folder = self.root / "packings" / f"p{p:03d}"
        with self._locked(folder):
            return self._packing(p, folder)

    def _packing(self, p: int, folder: Path) -> Path:
        if not self._done(folder):
            self.ran += 1
            meta = runs.run_stage("settle", folder, {"setup": self.setup, **self.settings,
                                                     **runs.packing_seeds(p)})
            if meta["status"] != "ok":
                raise RuntimeError(f"settle of packing {p} failed: {meta.get('error')}")
        return folder / "packing.restart"

    def drag_folder(self, p: int, variables: dict) -> Path:
        name = "baseline" if not variables else "_".join(
            f"{k}={_value_name(v) if isinstance(v, float) else v}" for k, v in sorted(variables.items()))
        return self.root / "drags" / name / f"p{p:03d}"

    def drag(self, p: int, variables: dict) -> pd.DataFrame:
        folder = self.drag_folder(p, variables)
        if not self._done(folder):
            packing = self.packing(p)  # outside this folder's lock (it takes its own)
            with self._locked(folder):
                self._drag(p, variables, folder, packing)
        return pd.read_csv(folder / "series.csv", usecols=["time_s", "tension_N"])

    def _drag(self, p: int, variables: dict, folder: Path, packing: Path) -> None:
        if not self._done(folder):
            # a failed run is tried again once per process (it may have failed under other
            # drag defaults); a second failure is final
            key = str(folder)
            if self._failed(folder) and key in self._retried:
                raise RuntimeError(f"drag {folder} failed: {self._failed(folder)}")
            self._retried.add(key)
            self.ran += 1
            meta = runs.run_stage("drag", folder, {"setup": self.setup, **self.settings,
                                                   **DRAG_DEFAULTS, **variables, "packing": packing})
            if meta["status"] != "ok":
                raise RuntimeError(f"drag {folder} failed: {meta.get('error')}")

    def drags(self, jobs: list[tuple[int, dict]]) -> list[pd.DataFrame]:
        """Several drags, `self.jobs` at a time (settles first, so no packing is settled twice)."""
        packings = sorted({p for p, _ in jobs})
        with ThreadPoolExecutor(self.jobs) as pool:
            list(pool.map(self.packing, packings))
            return list(pool.map(lambda j: self.drag(*j), jobs))

    def base_settings(self) -> dict:
        base = {"K": 20000.0} if self.setup == "calibration" else {"K": 1000.0}
        return {**base, **{k: float(v) for k, v in self.settings.items() if k == "K"}}


# ------------------------------------------------------------------ diagnosis

def _chi2(record: dict, mean: dict, sd: dict, names: list[str]) -> float:
    total = 0.0
    for n in names:
        r, m = record.get(n, np.nan), mean.get(n, np.nan)
        if np.isfinite(r) and np.isfinite(m):
            total += ((r - m) / sd[n]) ** 2
    return total


def _interp_shift(us: list[float], shifts: list[dict], u: float, names: list[str]) -> dict:
    """Feature shift at coordinate u, linear between the fingerprint points (0 at u = 0),
    extrapolated linearly past the outermost ones."""
    order = np.argsort(us)
    us_s = np.array(us, float)[order]
    out = {}
    for n in names:
        ys = np.array([shifts[i].get(n, np.nan) for i in order], float)
        ok = np.isfinite(ys)
        if ok.sum() < 2:
            out[n] = np.nan
            continue
        x, y = us_s[ok], ys[ok]
        if u <= x[0]:
            out[n] = y[0] + (u - x[0]) * (y[1] - y[0]) / (x[1] - x[0])
        elif u >= x[-1]:
            out[n] = y[-1] + (u - x[-1]) * (y[-1] - y[-2]) / (x[-1] - x[-2])
        else:
            out[n] = float(np.interp(u, x, y))
    return out


class Diagnosis:
    def __init__(self, recording: Recording, sim: Simulator, seeds: int = 10,
                 effect_names: list[str] | None = None, log=print):
        if seeds < FINGERPRINT_PACKINGS + 3:
            raise ValueError(f"--seeds must be at least {FINGERPRINT_PACKINGS + 3}, got {seeds}")
        self.rec = recording
        self.sim = sim
        self.packings = list(range(seeds))
        self.fp_packings = self.packings[:FINGERPRINT_PACKINGS]
        self.heldout = self.packings[FINGERPRINT_PACKINGS:FINGERPRINT_PACKINGS + HELDOUT_MAX]
        self.effects = [fx.EFFECTS[n] for n in (effect_names or list(fx.EFFECTS))]
        self.log = log
        self.timing = {}

    # the recording's times, cut to the shortest simulated drag
    def _times(self, sims: list[pd.DataFrame]) -> np.ndarray:
        # 0.02 s short of the shortest drag: the start detection of the simulated traces may
        # place their start a little late
        t_end = min([float(s["time_s"].iloc[-1]) - 0.02 for s in sims] + [float(self.rec.t[-1])])
        return self.rec.t[self.rec.t <= t_end]

    def _feat(self, sim: pd.DataFrame, p: int, effect=None, value=None) -> dict:
        """Features of a simulated drag seen exactly as the recording was: a quiet lead-in, the
        recording's rate and noise, the same start detection and zeroing."""
        lead = 0.05
        t = np.arange(0.0, lead + self.t_end + 0.02, 1.0 / self.rec.rate)
        f = as_recorded(sim, np.clip(t - lead, 0.0, None), self.rec.noise, seed=1000 + p,
                        effect=effect, value=value)
        try:
            start = rec.detect_start(t, f)
        except rec.RecordingError:  # a drag that never loads the wire above the noise
            start = lead
        zero = float(np.median(f[t < start])) if (t < start).sum() else 0.0
        keep = (t >= start) & (t - start <= self.t_end)
        return features(t[keep] - start, f[keep] - zero, self.drop_min)

    def run(self) -> dict:
        t0 = time.monotonic()
        base_vars = self.sim.base_settings()
        self.log(f"diagnose: baseline ensemble, {len(self.packings)} packings")
        base = self.sim.drags([(p, {}) for p in self.packings])
        self.base_series = dict(zip(self.packings, base))
        self.times = self._times(base)
        self.t_end = float(self.times[-1])
        self.timing["baseline_s"] = time.monotonic() - t0
        peaks = [float(np.percentile(s["tension_N"], 99)) for s in base]
        self.drop_min = 0.05 * float(np.median(peaks))
        rec_feat = features(self.times, self.rec.f[:len(self.times)], self.drop_min)
        base_feat = pd.DataFrame([self._feat(s, p) for p, s in self.base_series.items()],
                                 index=self.packings)
        self.base_features = base_feat
        cmp = compare(rec_feat, base_feat, floor=resolution(self.rec.rate))
        self.comparison = cmp
        names = list(cmp["feature"])
        sd = dict(zip(cmp["feature"], cmp["sd"]))
        mean0 = base_feat.mean().to_dict()
        off = cmp[cmp["off"]]
        result = {
            "recording": str(self.rec.path), "setup": self.sim.setup, "settings": self.sim.settings,
            "start_s": self.rec.start, "zero_N": self.rec.zero, "noise_N": self.rec.noise,
            "rate_hz": self.rec.rate, "compared_duration_s": float(self.times[-1]),
            "ensemble": {"packings": self.packings, "n": len(self.packings)},
            "critical_t": float(cmp["critical"].iloc[0]) if len(cmp) else None,
            "mismatch": bool(len(off) > 0),
            "located": self._locate(cmp),
            "ranking": [], "diagnosis": "none", "fitted": {}, "fit_before": None, "fit_after": None,
        }
        chi2_0 = _chi2(rec_feat, mean0, sd, names)
        result["chi2_baseline"] = chi2_0

        # fingerprints: the predicted feature shift of every effect at its fingerprint magnitudes
        t1 = time.monotonic()
        deck_jobs = [(p, e.variables(m, base_vars)) for e in self.effects if e.kind == "deck"
                     for m in e.magnitudes for p in self.fp_packings]
        if deck_jobs:
            self.log(f"diagnose: fingerprints, {len(deck_jobs)} drags (cached after the first time)")
            self.sim.drags(deck_jobs)
        self.fingerprints = {e.name: self._fingerprint(e, names, base_vars) for e in self.effects}
        self.timing["fingerprints_s"] = time.monotonic() - t1
        zrec = np.array([(rec_feat[n] - mean0[n]) / sd[n] for n in names])
        zmem = np.array([[(base_feat.loc[p, n] - mean0[n]) / sd[n] for n in names] for p in self.packings])
        dirs = {f"{name} {fx.from_coordinate(fx.EFFECTS[name], u):.3g}":
                np.array([shift[n] / sd[n] for n in names])
                for name, fp in self.fingerprints.items() for u, shift in fp}
        self.directional = directional(zrec, zmem, dirs)
        result["directional"] = self.directional
        n_dir = sum(d["off"] for d in self.directional)
        result["mismatch"] = bool(len(off) > 0 or n_dir > 0)
        self.log(f"diagnose: {len(off)} of {len(cmp)} features off (|t| > {result['critical_t']:.2f}), "
                 f"{n_dir} of {len(self.directional)} effect directions off; chi2 {chi2_0:.1f}")
        if not result["mismatch"]:
            self.timing["total_s"] = time.monotonic() - t0
            result["timing"] = self.timing
            result["simulations_run"] = self.sim.ran
            return result

        # fits
        ranking = []
        for e in self.effects:
            ranking.append(self._fit(e, rec_feat, mean0, sd, names, chi2_0, base_vars))
        ranking.sort(key=lambda r: r["explained"], reverse=True)
        result["ranking"] = ranking
        best = ranking[0]
        result["diagnosis"] = best["effect"]
        result["fitted"] = best["parameters"]
        e = fx.EFFECTS[best["effect"]]
        # rerun on the held-out packings at the fitted value
        t2 = time.monotonic()
        value = best["value"]
        heldout_base = self.base_features.loc[self.heldout]
        if e.kind == "deck":
            sims = self.sim.drags([(p, e.variables(value, base_vars)) for p in self.heldout])
            after = pd.DataFrame([self._feat(s, p) for p, s in zip(self.heldout, sims)])
            self.fitted_series = dict(zip(self.heldout, sims))
            self.fitted_effect = (None, None)
        else:
            after = pd.DataFrame([self._feat(self.base_series[p], p, e, value) for p in self.heldout])
            self.fitted_series = {p: self.base_series[p] for p in self.heldout}
            self.fitted_effect = (e, value)
        self.timing["fit_after_s"] = time.monotonic() - t2
        result["fit_before"] = self._fit_quality(rec_feat, heldout_base, sd, names)
        result["fit_after"] = self._fit_quality(rec_feat, after, sd, names)
        self.timing["total_s"] = time.monotonic() - t0
        result["timing"] = self.timing
        result["simulations_run"] = self.sim.ran
        return result

    def _fit_quality(self, rec_feat, ens: pd.DataFrame, sd: dict, names: list[str]) -> dict:
        mean = ens.mean().to_dict()
        tvals = {n: (rec_feat[n] - mean[n]) / sd[n] for n in names
                 if np.isfinite(rec_feat.get(n, np.nan)) and np.isfinite(mean.get(n, np.nan))}
        crit = float(self.comparison["critical"].iloc[0])
        return {"chi2": float(sum(v * v for v in tvals.values())),
                "max_abs_t": float(max(abs(v) for v in tvals.values())),
                "features_off": int(sum(abs(v) > crit for v in tvals.values())),
                "packings": list(self.heldout)}

    def _fingerprint(self, e: fx.Effect, names: list[str], base_vars: dict) -> list[tuple[float, dict]]:
        """[(fit coordinate, {feature: shift})] at the effect's fingerprint magnitudes: deck
        effects paired on the fingerprint packings, chain effects on every baseline packing."""
        out = []
        packings = self.fp_packings if e.kind == "deck" else self.packings
        base = {p: self.base_features.loc[p] for p in packings}
        for m in e.magnitudes:
            if e.kind == "deck":
                feats = [self._feat(self.sim.drag(p, e.variables(m, base_vars)), p) for p in packings]
            else:
                feats = [self._feat(self.base_series[p], p, e, m) for p in packings]
            shift = {n: float(np.nanmean([f[n] - base[p][n] for f, p in zip(feats, packings)]))
                     for n in names}
            out.append((fx.fit_coordinate(e, m), shift))
        return out

    def _fit(self, e: fx.Effect, rec_feat, mean0, sd, names, chi2_0, base_vars) -> dict:
        lo, hi = (fx.fit_coordinate(e, v) for v in e.prior)
        lo, hi = min(lo, hi), max(lo, hi)
        if e.kind == "chain":
            # exact: the effect applied to every baseline trace
            def mean_at(u):
                v = fx.from_coordinate(e, u)
                return pd.DataFrame([self._feat(self.base_series[p], p, e, v)
                                     for p in self.packings]).mean().to_dict()
        else:
            us = [u for u, _ in self.fingerprints[e.name]] + [0.0]
            shifts = [sh for _, sh in self.fingerprints[e.name]] + [{n: 0.0 for n in names}]

            def mean_at(u):
                s = _interp_shift(us, shifts, u, names)
                return {n: mean0[n] + s[n] for n in names}
        if lo == hi:  # no parameter (cable_slack): the effect at its one value
            grid = np.array([lo])
        else:
            grid = np.linspace(lo, hi, 41 if e.kind == "chain" else 401)
        chi = np.array([_chi2(rec_feat, mean_at(u), sd, names) for u in grid])
        i = int(np.argmin(chi))
        if e.kind == "chain" and len(grid) > 1:  # refine around the grid minimum
            a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
            fine = np.linspace(a, b, 21)
            chi_f = np.array([_chi2(rec_feat, mean_at(u), sd, names) for u in fine])
            grid = np.concatenate([grid, fine])
            chi = np.concatenate([chi, chi_f])
            order = np.argsort(grid)
            grid, chi = grid[order], chi[order]
            i = int(np.argmin(chi))
        u_best, chi_best = float(grid[i]), float(chi[i])
        # uncertainty: chi2 = chi2_min + delta, delta = 1 scaled by the reduced chi2 when the
        # best fit is still poor (Birge ratio); a parabola through the points nearest the minimum
        # when the grid is coarser than that
        delta = max(1.0, chi_best / max(len(names) - 1, 1))
        within = grid[chi <= chi_best + delta]
        u_lo, u_hi = float(within.min()), float(within.max())
        if len(grid) >= 5:
            near = np.argsort(np.abs(grid - u_best))[:5]
            a2 = np.polyfit(grid[near], chi[near], 2)[0]
            if a2 > 0:
                half = math.sqrt(delta / a2)
                u_lo, u_hi = min(u_lo, u_best - half), max(u_hi, u_best + half)
        u_lo, u_hi = max(u_lo, lo), min(u_hi, hi)
        value = fx.from_coordinate(e, u_best)
        entry = {"effect": e.name, "kind": e.kind, "value": value,
                 "evidence": {"chi2_absent": chi2_0, "chi2_fitted": chi_best,
                              "delta_chi2": chi2_0 - chi_best, "n_parameters": 0 if lo == hi else 1},
                 "explained": float(1 - chi_best / chi2_0) if chi2_0 > 0 else 0.0,
                 "parameters": {}}
        if e.parameter:
            v_lo, v_hi = sorted([fx.from_coordinate(e, u_lo), fx.from_coordinate(e, u_hi)])
            entry["parameters"] = {e.parameter: {"value": value, "low": v_lo, "high": v_hi,
                                                 "sd": 0.5 * (v_hi - v_lo), "unit": e.unit,
                                                 "at_prior_edge": bool(i == 0 or i == len(grid) - 1)}}
            if e.name == "chain_compliance" and u_best > 0:
                k = float(base_vars["K"])
                entry["parameters"]["K_chain_N_per_m"] = {"value": k / u_best, "unit": "N/m"}
        return entry

    def _locate(self, cmp: pd.DataFrame) -> dict:
        if cmp.empty:
            return {"features": [], "windows": []}
        feats = [{"feature": r.feature, "t": float(r.t), "p_value": float(r.p_value),
                  "recording": float(r.recording), "ensemble_mean": float(r.mean),
                  "ensemble_sd": float(r.sd), "off": bool(r.off)} for r in cmp.itertuples()]
        edges = np.linspace(0, float(self.times[-1]), N_WINDOWS + 1)
        windows = []
        for i in range(N_WINDOWS):
            w = cmp[cmp["feature"].str.endswith(f"_w{i + 1}")]
            windows.append({"window": i + 1, "t_from_s": float(edges[i]), "t_to_s": float(edges[i + 1]),
                            "tether_from_m": float(edges[i] * self.tether_speed()),
                            "tether_to_m": float(edges[i + 1] * self.tether_speed()),
                            "features": {r.feature: float(r.t) for r in w.itertuples()},
                            "off": bool(w["off"].any())})
        return {"features": feats, "windows": windows}

    def tether_speed(self) -> float:
        return float(self.sim.settings.get("V", 1.0))


# --------------------------------------------------------------------- report

def write_report(d: Diagnosis, result: dict, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    t = d.times
    rec_f = d.rec.f[:len(t)]
    windows = result["located"]["windows"]

    def traces(name, series, color, label, title, effect=None, value=None, shade=()):
        fig, ax = plt.subplots(figsize=(8, 3.6))
        for i, s in enumerate(series.values()):
            ax.plot(t, as_recorded(s, t, 0.0, 0, effect, value), color=color, lw=0.6,
                    label=label if i == 0 else None)
        ax.plot(t, rec_f, color="k", lw=0.9, label="recording")
        for w in shade:
            ax.axvspan(w["t_from_s"], w["t_to_s"], color="tab:red", alpha=0.12, lw=0)
        ax.set_xlabel("time since the drag start [s]")
        ax.set_ylabel("tension T [N]")
        ax.set_title(title)
        ax.legend(fontsize=8, loc="upper left")
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)

    traces("recording_vs_baseline.png", d.base_series, "0.6", "baseline drags (one per packing)",
           "recording vs baseline ensemble (shaded: windows that differ)", shade=[w for w in windows if w["off"]])
    if result["ranking"]:
        r = result["ranking"]
        fig, ax = plt.subplots(figsize=(6, 3.4))
        ax.barh([x["effect"] for x in r][::-1], [max(x["explained"], 0) for x in r][::-1], color="tab:blue")
        ax.set_xlabel("share of the mismatch (chi2) explained")
        ax.set_xlim(0, 1)
        fig.tight_layout()
        fig.savefig(out / "ranking.png", dpi=90)
        plt.close(fig)
        e, v = d.fitted_effect
        traces("recording_vs_fitted.png", d.fitted_series, "tab:orange",
               f"model with {result['diagnosis']} (held-out packings)",
               "recording vs the model with the fitted effect", e, v)

    lines = ["# Mismatch diagnosis", "", f"Recording: `{result['recording']}`  ",
             f"Setup: {result['setup']} {result['settings'] or '(deck defaults)'}; baseline ensemble of "
             f"{result['ensemble']['n']} packings.  ",
             f"Drag start found at {result['start_s']:.4f} s; load-cell zero {result['zero_N']:.3g} N; "
             f"noise {result['noise_N']:.3g} N (sd); {result['rate_hz']:.0f} Hz; "
             f"{result['compared_duration_s']:.3f} s compared.", "", "## In plain words", "",
             plain_words(result), "", "![recording vs baseline](recording_vs_baseline.png)", "",
             "## Features that differ", "",
             f"A feature differs when |t| > {result['critical_t']:.2f} (Student t, Bonferroni over "
             f"all features at alpha/2 = {ALPHA / 2}; the matched-filter test below has the other "
             f"half).", "", "| feature | recording | baseline mean | sd | t |",
             "| --- | --- | --- | --- | --- |"]
    for f in result["located"]["features"][:12]:
        lines.append(f"| {f['feature']} | {f['recording']:.4g} | {f['ensemble_mean']:.4g} | "
                     f"{f['ensemble_sd']:.3g} | {f['t']:+.1f}{' **off**' if f['off'] else ''} |")
    if result.get("directional"):
        lines += ["", "## Shifts along each effect's signature (matched filter)", "",
                  f"One-sided t of the recording's projection on the effect's predicted shift; off when "
                  f"t > {result['directional'][0]['critical']:.2f}.", "", "| effect at magnitude | t |",
                  "| --- | --- |"]
        for dd in result["directional"][:8]:
            lines.append(f"| {dd['direction']} | {dd['t']:+.1f}{' **off**' if dd['off'] else ''} |")
    if result["ranking"]:
        lines += ["", "## Ranking of the effects", "", "| effect | fitted | explained | chi2 |",
                  "| --- | --- | --- | --- |"]
        for r in result["ranking"]:
            par = "; ".join(f"{k} = {v['value']:.3g}" + (f" ± {v['sd']:.2g}" if "sd" in v else "")
                            for k, v in r["parameters"].items())
            lines.append(f"| {r['effect']} | {par or '-'} | {r['explained']:.2f} | "
                         f"{r['evidence']['chi2_fitted']:.1f} |")
        lines += ["", "![ranking](ranking.png)", "",
                  f"Held-out packings {result['fit_after']['packings']}: chi2 "
                  f"{result['fit_before']['chi2']:.1f} -> {result['fit_after']['chi2']:.1f}, "
                  f"features off {result['fit_before']['features_off']} -> "
                  f"{result['fit_after']['features_off']}.", "", "![fitted](recording_vs_fitted.png)"]
    (out / "report.md").write_text("\n".join(lines) + "\n")


def plain_words(r: dict) -> str:
    if not r["mismatch"]:
        return ("The recording is within the scatter the model shows from one packing of the grains "
                "to the next: none of its statistics is significantly off, so no missing physics is "
                "claimed and nothing was fitted.")
    best = r["ranking"][0]
    e = fx.EFFECTS[best["effect"]]
    off = [f["feature"] for f in r["located"]["features"] if f["off"]]
    wins = [w for w in r["located"]["windows"] if w["off"]]
    where = (", mostly in " + ", ".join(f"{w['t_from_s']:.2f}-{w['t_to_s']:.2f} s" for w in wins)
             if wins else "")
    par = "".join(f" ({k} ≈ {v['value']:.3g}{' ' + v['unit'] if v.get('unit') not in ('', '-') else ''})"
                  for k, v in list(best["parameters"].items())[:1])
    fa, fb = r["fit_after"], r["fit_before"]
    dirs = [d["direction"] for d in r.get("directional", []) if d["off"]]
    what = (f"in {len(off)} statistic(s) ({', '.join(off[:5])}){where}" if off else
            f"in no single statistic, but its statistics are shifted together the way "
            f"{', '.join(dirs[:3])} would shift them")
    return (f"The recording differs from the model {what}. "
            f"Of the effects the model leaves out, the best explanation is **{e.name}**: {e.words}{par}. "
            f"It explains {100 * best['explained']:.0f} % of the mismatch; rerun on packings not used to "
            f"fit, the mismatch measure falls from {fb['chi2']:.0f} to {fa['chi2']:.0f} and the number of "
            f"statistics still off from {fb['features_off']} to {fa['features_off']}.")


# ------------------------------------------------------------------------ CLI

def diagnose(recording_path: Path, out: Path, setup: str = "calibration", settings: dict | None = None,
             seeds: int = 10, jobs: int = 1, effect_names: list[str] | None = None,
             cache: Path | None = None, log=print) -> dict:
    sim = Simulator(cache or runs.REPO / "runs" / "diagnose-cache", setup, settings, jobs, log)
    # the scale the tension must be near (refuses kN for N): the first baseline drag's peak
    first = sim.drag(0, {})
    expected = float(np.percentile(first["tension_N"], 99))
    recording = Recording(recording_path, expected)
    d = Diagnosis(recording, sim, seeds, effect_names, log)
    result = d.run()
    out.mkdir(parents=True, exist_ok=True)
    runs.write_json_atomic(out / "diagnosis.json", json.loads(json.dumps(result, default=_json)))
    write_report(d, result, out)
    return result


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(type(o))


def _parse_set(items: list[str]) -> dict:
    out = {}
    for it in items or []:
        if "=" not in it:
            raise rec.RecordingError(f"--set {it!r}: expected NAME=VALUE")
        k, v = it.split("=", 1)
        out[k] = v
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="intruder-diagnose", description=__doc__.splitlines()[0])
    p.add_argument("recording", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--setup", choices=["calibration", "parametric"], default="calibration")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--effects", help="comma-separated subset of: " + ",".join(fx.EFFECTS))
    p.add_argument("--cache", type=Path)
    a = p.parse_args(argv)
    try:
        names = a.effects.split(",") if a.effects else None
        unknown = [n for n in names or [] if n not in fx.EFFECTS]
        if unknown:
            raise rec.RecordingError(f"--effects: unknown effect(s) {', '.join(unknown)}; "
                                     f"known: {', '.join(fx.EFFECTS)}")
        if a.seeds < FINGERPRINT_PACKINGS + 3:
            raise rec.RecordingError(f"--seeds must be at least {FINGERPRINT_PACKINGS + 3}, got {a.seeds}")
        # the recording is validated before any simulation runs (scale checked later)
        rec.read_recording(a.recording)
        result = diagnose(a.recording, a.out, a.setup, _parse_set(a.set), a.seeds, a.jobs, names, a.cache)
    except rec.RecordingError as e:
        print(f"intruder-diagnose: {e}", file=sys.stderr)
        return 2
    print(f"intruder-diagnose: mismatch {result['mismatch']}, diagnosis {result['diagnosis']}; "
          f"{a.out / 'report.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
