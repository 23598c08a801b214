#!/usr/bin/env python3
"""Proof of the mismatch diagnosis: recordings with concealed effects, diagnosed blind.

    .venv/bin/python benchmarks/bench_diagnose.py --profile full --out runs/diagnose-proof [--jobs 2]
    .venv/bin/python benchmarks/bench_diagnose.py --profile ci   --out runs/diagnose-proof-ci
    (--spin: the recordings also carry the intruder's spin, as from a gyroscope in it;
     --positions: the tether's and the intruder's positions, as from two encoders)

Each recording is made from a drag of a packing the diagnosis never sees
(packings 100 and up; its baseline uses packings 0 .. seeds-1), with one
effect switched on at a magnitude chosen here (deck effects: a drag with the
effect; chain effects: the measuring-chain model applied to a baseline drag of
that packing), or with none (null recordings). Then it is "recorded": sampled
at a rate drawn from 500 / 1000 / 2000 Hz, Gaussian load-cell noise of 0.3 N
(sd), a zero offset drawn in 0.5 .. 3 N and a quiet lead-in drawn in
0.05 .. 0.3 s before the drag starts. The diagnosis gets only the CSV file
(time_s, tension_N) and the setup: not the effect, its magnitude, the packing,
the start, the rate or the noise. With ``--spin`` the recordings have a third column,
``intruder_wy_rad_s``: the drag's own spin of the intruder (zero in the lead-in) with a bias
drawn in -0.5 .. 0.5 rad/s and 0.6 rad/s of noise, drawn after the tension's (so the tension
columns are those of the same recording without ``--spin``). With ``--positions`` they have
``tether_x_m`` and ``intruder_x_m`` too: the drag's positions (at rest at their first value in
the lead-in) with an encoder zero drawn in 0 .. 0.1 m each and Gaussian noise of
POSITION_NOISE, drawn after the spin's (so the columns before are those of the recording
without ``--positions``). This generator's encoders are not the rig's (benchmarks/rig/chain.py:
2e-5 m noise, 1e-5 m steps): unquantised, noisier, with an offset.

Prints and writes (OUT/proof.md, OUT/proof.json): the confusion table (true
effect -> diagnosed effect), the parameter recovery (relative error against
the truth), the null recordings' false-claim rate, the smallest magnitude of
each effect still detected (a scan of weaker magnitudes on one packing; for
those only whether the right effect is ranked first), and the wall time of
each diagnosis.
"""
from __future__ import annotations

import argparse
import json
import math
import time
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import effects as fx
from intruder.diagnosis.chain import as_recorded
from intruder.diagnosis.ensemble import FINGERPRINT_PACKINGS, HELDOUT
from intruder.diagnosis.simulator import SPIN_COLUMN, Simulator
from intruder.tables import markdown

NOISE_N = 0.3
SPIN_NOISE = 0.6  # [rad/s]
POSITION_NOISE = 3e-5  # [m], each encoder

PROFILES = {
    # the paper's calibration box pulled along x (the independent rig's set-up, benchmarks/rig/,
    # so that both generators are diagnosed against the same baseline); six effects at a plain
    # and a subtle magnitude, ten null recordings
    "full": {"settings": {"wire_guide": "0"}, "seeds": 12, "max_seeds": 20, "nulls": 10,
             "cases": [("chain_compliance", 1.5), ("drag_ramp", 0.2), ("pulley_friction", 0.3),
                       ("rolling_resistance", 0.25), ("wall_friction", 0.8), ("sensor_lowpass", 10.0),
                       ("chain_compliance", 0.5), ("drag_ramp", 0.08), ("pulley_friction", 0.12),
                       ("rolling_resistance", 0.1), ("wall_friction", 0.45), ("sensor_lowpass", 40.0)],
             "scan": {}, "effects": None},
    # CI: a shorter box (0.6 m, stop at 0.5 m), four effects searched, three recordings with effects
    "ci": {"settings": {"box_x": "0.6", "x_stop_m": "0.5", "wire_guide": "0"}, "seeds": 8, "max_seeds": 8,
           "nulls": 2,
           "cases": [("sensor_lowpass", 40.0), ("pulley_friction", 0.35), ("drag_ramp", 0.2)],
           "scan": {}, "effects": ["sensor_lowpass", "pulley_friction", "drag_ramp", "chain_compliance"]},
}


def make_recording(series: pd.DataFrame, path: Path, rng: np.random.Generator,
                   effect: fx.Effect | None = None, value: float | None = None, spin: bool = False,
                   positions: bool = False) -> dict:
    rate = float(rng.choice([500.0, 1000.0, 2000.0]))
    lead = float(rng.uniform(0.05, 0.3))
    zero = float(rng.uniform(0.5, 3.0))
    duration = float(series["time_s"].iloc[-1])
    t = np.arange(0.0, lead + duration, 1.0 / rate)
    chain = [(effect, value)] if effect is not None and effect.kind == "chain" else []
    drag = as_recorded(series, np.clip(t - lead, 0.0, None), 0.0, 0, chain)
    drag[t < lead] = 0.0
    f = zero + drag + rng.normal(0.0, NOISE_N, len(t))
    columns = {"time_s": t, "tension_N": f}
    cond = {"rate_hz": rate, "lead_s": lead, "zero_N": zero}
    if spin:
        bias = float(rng.uniform(-0.5, 0.5))
        w = np.where(t < lead, 0.0, np.interp(t - lead, series["time_s"], series[SPIN_COLUMN], left=0.0))
        columns[SPIN_COLUMN] = w + bias + rng.normal(0.0, SPIN_NOISE, len(t))
        cond["spin_bias_rad_s"] = bias
    if positions:
        st = series["time_s"].to_numpy(float)
        for c in ("tether_x_m", "intruder_x_m"):
            zero_x = float(rng.uniform(0.0, 0.1))
            x = series[c].to_numpy(float)
            seen = np.interp(t - lead, np.concatenate([[0.0], st]), np.concatenate([[x[0]], x]))
            columns[c] = zero_x + seen + rng.normal(0.0, POSITION_NOISE, len(t))
            cond[f"{c}_zero"] = zero_x
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(columns).to_csv(path, index=False, float_format="%.6g")
    return cond


def fresh_cost(sim: Simulator, seeds: int, effect_names: list[str] | None) -> dict:
    """Measured wall time (1 rank each, from the cache's meta.json) of the LIGGGHTS runs a
    diagnosis with an empty cache needs: the baseline settles and drags, the fingerprint drags,
    and the gate's reruns (at most the best, the runner-up and a pair on HELDOUT packings each,
    costed at the mean baseline drag)."""
    def wall(folder: Path) -> float:
        m = json.loads((folder / "meta.json").read_text())
        return float(m["wall_time_s"]) * int(m.get("ranks", 1))
    base = sim.base_settings()
    settles = [wall(sim.packing_folder(p)) for p in range(seeds)]
    drags = [wall(sim.drag_folder(p, {})) for p in range(seeds)]
    fps = [wall(sim.drag_folder(p, e.variables(m, base)))
           for e in (fx.EFFECTS[n] for n in (effect_names or fx.EFFECTS)) if e.kind == "deck"
           for m in e.magnitudes + e.prior_edges for p in range(FINGERPRINT_PACKINGS)]
    refit = 3 * HELDOUT * (sum(drags) / len(drags))
    total = sum(settles) + sum(drags) + sum(fps) + refit
    return {"settles_s": sum(settles), "baseline_drags_s": sum(drags), "fingerprint_drags_s": sum(fps),
            "n_fingerprint_drags": len(fps), "refit_s": refit, "core_s": total}


def relative_error(effect: str, fitted: dict, truth: float) -> float | None:
    e = fx.EFFECTS[effect]
    if not e.parameter or e.parameter not in fitted:
        return None
    return abs(fitted[e.parameter]["value"] - truth) / abs(truth)


def fit_z(r: dict) -> float | None:
    """(fitted - truth) / reported sd of a recording diagnosed right, else None."""
    e = fx.EFFECTS.get(r["truth"])
    if r["rel_error"] is None or not e or not e.parameter:
        return None
    par = r["fitted"].get(e.parameter, {})
    sd = par.get("sd")
    if not isinstance(sd, (int, float)) or not math.isfinite(sd) or sd <= 0:
        return None
    return (par["value"] - r["value"]) / sd


def tables(rows: list[dict], scan: dict) -> list[str]:
    """The proof's tables as lines: the confusion table (recordings named scan_* left out),
    every recording, and with `scan` the smallest magnitude still detected."""
    df = pd.DataFrame(rows)
    main_rows = df[~df["recording"].str.startswith("scan_")]
    labels = sorted(set(main_rows["truth"]) | set(main_rows["diagnosis"]))
    confusion = []
    for tr in sorted(set(main_rows["truth"])):
        sub = main_rows[main_rows["truth"] == tr]
        confusion.append([tr] + [str(int((sub["diagnosis"] == c).sum())) for c in labels])

    def fmt(v, spec):
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)

    every = []
    for r in rows:
        e = fx.EFFECTS.get(r["diagnosis"])
        fitted = r["fitted"].get(e.parameter, {}).get("value") if e and e.parameter else None
        sd = r["fitted"].get(e.parameter, {}).get("sd") if fitted is not None else None
        z = fit_z(r)
        chi = "" if r["chi2_before"] is None else f"{r['chi2_before']:.0f} -> {r['chi2_after']:.0f}"
        every.append([r["recording"], f"{r['truth']} {fmt(r['value'], 'g')}", r["diagnosis"], f"{r['features_off']}",
                      fmt(r["explained"], ".2f"), fmt(fitted, ".3g") + (f" ± {sd:.2g}" if sd is not None else ""),
                      fmt(r["rel_error"], ".0%"), fmt(z, "+.1f"), chi, f"{r['wall_s']:.0f}"])
    lines = [*markdown(confusion, columns=["concealed \\ diagnosed"] + labels).splitlines(),
             "", "## Every recording", "",
             "`fitted`: the value ± its reported sd (the recording's packing scatter, the fingerprint's "
             "sampling noise and the recording's measurement error combined); `(fit - truth) / sd` "
             "where the right effect was named.", "",
             *markdown(every, columns=["recording", "concealed", "diagnosed", "features off", "explained", "fitted",
                                       "error", "(fit - truth) / sd", "chi2 before -> after", "s"]).splitlines()]
    if scan:
        found = []
        for e in scan:
            sub = df[(df["truth"] == e)]
            hit = sorted(sub[sub["diagnosis"] == e]["value"])
            miss = sorted(sub[sub["diagnosis"] != e]["value"])
            found.append([e, ", ".join(f"{v:g}" for v in hit) or "-", ", ".join(f"{v:g}" for v in miss) or "-"])
        lines += ["", "## Smallest magnitude still detected (one packing per effect)", "",
                  *markdown(found, columns=["effect", "magnitudes diagnosed right", "missed"]).splitlines()]
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", choices=sorted(PROFILES), default="ci")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--cache", type=Path, help="simulation cache (default OUT/cache)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--seed", type=int, default=20261213, help="random seed of the recording conditions")
    p.add_argument("--only", help="comma-separated recording names (a part of the plan)")
    p.add_argument("--spin", action="store_true", help="the recordings carry the intruder's spin too")
    p.add_argument("--positions", action="store_true",
                   help="the recordings carry the tether's and the intruder's positions too")
    a = p.parse_args(argv)
    prof = PROFILES[a.profile]
    cache = a.cache or a.out / "cache"
    sim = Simulator(cache, "calibration", prof["settings"], a.jobs)
    base_vars = sim.base_settings()

    # the recordings: (name, true effect or None, value, packing)
    plan = [(f"null_{i}", None, None, 100 + i) for i in range(prof["nulls"])]
    plan += [(f"{e}_{v:g}", e, v, 200 + i) for i, (e, v) in enumerate(prof["cases"])]
    if a.only:
        plan = [x for x in plan if x[0] in a.only.split(",")]
    for i, (e, values) in enumerate(prof["scan"].items()):
        packing = 200 + [c[0] for c in prof["cases"]].index(e)
        plan += [(f"scan_{e}_{v:g}", e, v, packing) for v in values]
    t0 = time.monotonic()
    jobs = [(pk, fx.EFFECTS[e].variables(v, base_vars) if e and fx.EFFECTS[e].kind == "deck" else {})
            for _, e, v, pk in plan]
    print(f"bench_diagnose: {len(plan)} recordings; simulating them ({len(set(map(str, jobs)))} drags)",
          flush=True)
    series = sim.drags(jobs)
    t_recordings = time.monotonic() - t0

    rows = []
    for (name, e, v, pk), s in zip(plan, series):
        effect = fx.EFFECTS[e] if e else None
        path = a.out / "recordings" / f"{name}.csv"
        side = path.with_suffix(".json")
        if path.exists() and side.exists():
            cond = json.loads(side.read_text())
        else:  # the recording conditions drawn per recording name: the same with --only
            cond = make_recording(s, path, np.random.default_rng([a.seed, zlib.crc32(name.encode())]),
                                  effect, v, a.spin, a.positions)
            side.write_text(json.dumps(cond))
        t1 = time.monotonic()
        done = a.out / "diagnoses" / name / "diagnosis.json"
        if done.exists() and done.stat().st_mtime > path.stat().st_mtime:
            res = json.loads(done.read_text())  # resumed: diagnosed before
        else:
            res = dg.diagnose(path, a.out / "diagnoses" / name, "calibration", prof["settings"], prof["seeds"],
                              a.jobs, prof["effects"], cache, log=lambda *x: None,
                              max_seeds=prof["max_seeds"], sim=sim)
        wall = time.monotonic() - t1
        row = {"recording": name, "truth": e or "none", "value": v, "packing": pk, **cond,
               "mismatch": res["mismatch"], "diagnosis": res["diagnosis"],
               "first_ranked": res["ranking"][0]["effect"] if res["ranking"] else "none",
               "explained": res["ranking"][0]["explained"] if res["ranking"] else None,
               "features_off": sum(f["off"] for f in res["located"]["features"]),
               "test_p": res["test"]["p"], "n": res["ensemble"]["n"],
               "fitted": res["fitted"], "rel_error": relative_error(e, res["fitted"], v)
               if e and res["diagnosis"] == e else None,
               "chi2_before": res["fit_before"]["chi2"] if res["fit_before"] else None,
               "chi2_after": res["fit_after"]["chi2"] if res["fit_after"] else None,
               "wall_s": wall}
        rows.append(row)
        fit = ""
        if row["rel_error"] is not None:
            par = fx.EFFECTS[e].parameter
            fit = f" fitted {par} = {res['fitted'][par]['value']:.3g} (truth {v:g}, error {row['rel_error']:.0%})"
        print(f"  {name:28s} -> {row['diagnosis']:18s} ({row['features_off']} features off){fit}, "
              f"{wall:.0f} s", flush=True)

    df = pd.DataFrame(rows)
    main_rows = df[~df["recording"].str.startswith("scan_")]
    nulls = main_rows[main_rows["truth"] == "none"]
    cases = main_rows[main_rows["truth"] != "none"]
    right = int((cases["diagnosis"] == cases["truth"]).sum())
    null_ok = int(nulls["diagnosis"].isin(["none", "unidentified"]).sum())
    rec_ok = cases["rel_error"].dropna()
    zs = [z for z in (fit_z(r) for r in rows if not r["recording"].startswith("scan_")) if z is not None]
    lines = [f"# Mismatch diagnosis: proof ({a.profile} profile)", "",
             f"Baseline: calibration setup {prof['settings'] or '(paper defaults)'}, {prof['seeds']} packings; "
             f"effects searched: {', '.join(prof['effects'] or fx.EFFECTS)}. Recordings from packings the "
             f"diagnosis does not use, sampled at 500-2000 Hz with {NOISE_N} N noise, a zero offset and an "
             f"unknown lead-in" + (f"; with the intruder's spin ({SPIN_NOISE} rad/s noise, a bias)" if a.spin
                                  else "")
             + (f"; with the tether's and intruder's positions ({POSITION_NOISE:g} m noise, an offset)"
                if a.positions else "") + ".", "",
             f"- right effect diagnosed: **{right} of {len(cases)}** recordings with a concealed effect",
             f"- null recordings with no effect named (none or unidentified): **{null_ok} of {len(nulls)}**",
             f"- parameters within 25 % of the truth: **{int((rec_ok <= 0.25).sum())} of {len(cases)}** "
             f"(of those diagnosed right: {int((rec_ok <= 0.25).sum())} of {len(rec_ok)})",
             f"- the truth within 2 reported sd of the fitted value (not a target): "
             f"**{sum(abs(z) <= 2 for z in zs)} of {len(zs)}** diagnosed right",
             f"- wall time per diagnosis (simulations cached, {a.jobs} jobs): median "
             f"{df['wall_s'].median():.0f} s, max {df['wall_s'].max():.0f} s; simulating the recordings "
             f"{t_recordings:.0f} s", "",
             "## Confusion table (rows: concealed effect; columns: diagnosis)", ""]
    lines += tables(rows, prof["scan"])
    cost = fresh_cost(sim, prof["seeds"], prof["effects"])
    lines += ["", "## Cost of one diagnosis with an empty cache (measured run times)", "",
              f"{prof['seeds']} settles {cost['settles_s']:.0f} s + {prof['seeds']} baseline drags "
              f"{cost['baseline_drags_s']:.0f} s + {cost['n_fingerprint_drags']} fingerprint drags "
              f"{cost['fingerprint_drags_s']:.0f} s + at most {3 * HELDOUT} gate reruns "
              f"~{cost['refit_s']:.0f} s = {cost['core_s'] / 60:.0f} core-min, i.e. "
              f"**{cost['core_s'] / 120:.0f} min on this machine's 2 cores** (2 runs at a time; the "
              f"runs' own wall times, some measured while other work shared the machine). With the "
              f"cache filled a diagnosis takes the seconds in the table above (plus the reruns of a "
              f"deck effect's fit)."]
    text = "\n".join(lines) + "\n"
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "proof.md").write_text(text)
    (a.out / "proof.json").write_text(json.dumps(rows, indent=1, default=str))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
