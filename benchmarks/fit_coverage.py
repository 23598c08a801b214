#!/usr/bin/env python3
"""Is the fitted value's reported sd honest? Coverage of the truth on recordings of known truth.

    .venv/bin/python benchmarks/fit_coverage.py --cache runs/diagnose-cache/calibration-<key>
                                                [--out DIR] [--cases all|chain]

Each pseudo-recording is a cached drag of the diagnosis cache (the calibration box pulled
along x, ``--set wire_guide=0``) on a packing the fit never uses. Deck effects use their own
cached drags; chain effects are applied to the baseline drag. The recording is made as
bench_diagnose makes its own: 500-2000 Hz, 0.3 N noise, a zero offset and a lead-in. It is
diagnosed up to the ranking, with the ensemble held at 12 packings, so the fit packings stay
0-7 and no drag is run. The true effect's entry of the ranking gives the fitted value and its
uncertainties. The script prints, per case, the scatter of the fitted values against the
median reported sd, and counts how often the truth lies within 1 and 2 sd:

- of the chi2 interval alone (``sd_chi2``, the uncertainty before 2026-12-20);
- of the chi2 interval combined with the fingerprint's sampling noise;
- of the reported ``sd``: the recording's packing scatter (``sd_packing``) combined with the
  fingerprint's (``sd_fingerprint``).

A calibrated sd holds the truth within 1 sd on ~68 % of the recordings and within 2 sd on ~95 %.
Every number it prints comes from the cache; a case whose drags are not all cached is skipped
and named.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import effects as fx
from intruder.diagnosis import mismatch
from intruder.diagnosis import recording as rec
from intruder.diagnosis.ensemble import members
from intruder.diagnosis.observation import observe
from intruder.diagnosis.ranking import rank
from intruder.diagnosis.simulator import Simulator
from intruder.tables import markdown

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("bench_diagnose", HERE / "bench_diagnose.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

# (effect, true value, packings): the values the cache holds on packings outside 0-7
CASES = [("pulley_friction", 0.3, range(12, 20)), ("sensor_lowpass", 20.0, range(12, 20)),
         ("rolling_resistance", 0.16425, range(8, 16)), ("rolling_resistance", 0.23175, range(8, 16)),
         ("rolling_resistance_epsd2", 0.243, range(8, 16)), ("rolling_resistance_epsd2", 0.05025, range(8, 16)),
         ("grain_friction", math.tan(math.radians(30.4555)), range(8, 16))]
SEEDS = 12  # the ensemble, held (no growth): fit packings 0-7


def fit_case(sim: Simulator, name: str, value: float, p: int, out: Path) -> dict | None:
    e = fx.EFFECTS[name]
    base = sim.base_settings()
    variables = e.variables(value, base) if e.kind == "deck" else {}
    if not sim.cached(p, variables):
        return None
    series = sim.drags([(p, variables)])[0]
    chain = (e, value) if e.kind == "chain" else (None, None)
    path = out / f"{name}_{value:.5g}_p{p:03d}.csv"
    bench.make_recording(series, path, np.random.default_rng(7000 + p), *chain)
    # the diagnosis's own stages, up to the ranking, the ensemble held at SEEDS packings
    recording = rec.load(path, dg.expected_peak(sim))
    quiet = lambda *a: None  # noqa: E731
    effects = fx.select(None)
    ens = members(sim, SEEDS, log=quiet)
    obs = observe(recording, ens, base["V"], *rec.channels(recording))
    tested = mismatch.test(sim, obs, ens, effects, base, SEEDS, quiet)
    entry = rank(obs, tested, effects, base).entry(name)
    par = entry["parameters"][e.parameter]
    return {"effect": name, "truth": value, "packing": p, "value": par["value"], "sd": par["sd"],
            "sd_chi2": par["sd_chi2"], "sd_packing": par.get("sd_packing"),
            "sd_fingerprint": par.get("sd_fingerprint"), "at_prior_edge": par["at_prior_edge"],
            "verdict": tested.result["verdict"]}


def summary(df: pd.DataFrame) -> str:
    err = df["value"] - df["truth"]
    zs = {"chi2 interval": err / df["sd_chi2"],
          "chi2 interval + fingerprint": err / np.hypot(df["sd_chi2"], df["sd_fingerprint"]),
          "reported sd (packing + fingerprint)": err / df["sd"]}
    rows = []
    for (name, truth), g in df.groupby(["effect", "truth"], sort=False):
        e = err[g.index]
        rows.append([name, f"{truth:.4g}", str(len(g)), f"{g['value'].std(ddof=1):.3g}", f"{np.sqrt(np.mean(e ** 2)):.3g}",
                     f"{g['sd_chi2'].median():.3g}", f"{g['sd'].median():.3g}",
                     *[str(int((z[g.index].abs() <= 2).sum())) for z in zs.values()]])
    lines = markdown(rows, columns=["effect", "truth", "recordings", "sd of the fits", "rms error",
                                    "median sd_chi2", "median reported sd", *[f"within 2 sd: {k}" for k in zs]])
    lines += "\n" + markdown([[k, f"{int((z.abs() <= 1).sum())} of {len(z)}", f"{int((z.abs() <= 2).sum())} of {len(z)}"]
                                for k, z in zs.items()], columns=["uncertainty", "truth within 1 sd", "within 2 sd"])
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache", type=Path, required=True, help="the diagnosis cache's calibration-<key> folder")
    p.add_argument("--out", type=Path, default=Path("runs/fit-coverage"))
    p.add_argument("--cases", choices=["all", "chain"], default="all")
    a = p.parse_args(argv)
    setup = json.loads((a.cache / "setup.json").read_text())
    sim = Simulator(a.cache.parent, setup["setup"], setup["settings"], 1, lambda *x: None)
    if sim.root.resolve() != a.cache.resolve():
        print(f"fit_coverage: {a.cache} is not the cache of the present model ({sim.root.name}); "
              f"its drags would not be the model's", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    rows, skipped = [], []
    for name, value, packings in CASES:
        if a.cases == "chain" and fx.EFFECTS[name].kind != "chain":
            continue
        for pk in packings:
            r = fit_case(sim, name, value, pk, a.out)
            if r is None:
                skipped.append(f"{name} {value:.4g} p{pk}")
                continue
            rows.append(r)
            print(f"fit_coverage: {name} {value:.4g} packing {pk}: fitted {r['value']:.4g} +- {r['sd']:.2g}", flush=True)
    if sim.ran:
        print(f"fit_coverage: {sim.ran} LIGGGHTS runs were started (expected none)", file=sys.stderr)
    df = pd.DataFrame(rows)
    df.to_csv(a.out / "coverage.csv", index=False)
    text = summary(df)
    (a.out / "coverage.md").write_text(text + "\n")
    print(text)
    if skipped:
        print(f"\nnot in the cache, skipped: {', '.join(skipped)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
