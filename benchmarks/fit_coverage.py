#!/usr/bin/env python3
"""Are the fitted value's sd and 90 % interval honest? Coverage of the truth on recordings of known truth.

    .venv/bin/python benchmarks/fit_coverage.py --cache DIR [--prepared runs/cache-full]
                                                [--setup calibration --set wire_guide=0]
                                                [--out DIR] [--cases all|chain] [--run] [--results FILE]

Each pseudo-recording is a drag of the model (the calibration box pulled along x,
``--set wire_guide=0``) on a packing the fit never uses, made into a recording by the own
generator (benchmarks/bench_diagnose.py's make_recording: 500-2000 Hz, 0.3 N noise, a zero
offset and a lead-in). Deck effects use drags with the effect (with ``--run`` the missing ones
are simulated, else their cases are skipped and named); chain effects are applied to the
baseline drag. Each is diagnosed with the diagnosis's own public stages up to the ranking, the
ensemble held at 12 packings (fit packings 0-7), and the true effect's entry gives the fitted
value, its sd and its 90 % interval. Printed, per case and in all: how often the truth lies
within the 90 % interval (about 90 % if it is calibrated), within 1 and 2 reported sd (~68 and
~95 %), and within the chi2 interval alone.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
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

# (effect, true value, packings outside the fit packings 0-7)
CASES = [
    ("pulley_friction", 0.3, range(12, 20)),
    ("sensor_lowpass", 20.0, range(12, 20)),
    ("sensor_lowpass_2nd", 40.0, range(12, 20)),
    ("rolling_resistance", 0.16425, range(8, 16)),
    ("rolling_resistance", 0.23175, range(8, 16)),
    ("rolling_resistance_epsd2", 0.243, range(8, 16)),
    ("rolling_resistance_epsd2", 0.05025, range(8, 16)),
    ("grain_friction", math.tan(math.radians(30.4555)), range(8, 16)),
    ("chain_compliance", 1.0, range(8, 16)),
    ("drag_ramp", 0.2, range(8, 16)),
]
SEEDS = 12  # the ensemble, held (no growth): fit packings 0-7


def fit_case(
    sim: Simulator, name: str, value: float, p: int, out: Path, run: bool = False
) -> dict | None:
    e = fx.EFFECTS[name]
    base = sim.base_settings()
    variables = e.variables(value, base) if e.kind == "deck" else {}
    if not run and not sim.cached(p, variables):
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
    entry = rank(obs, tested, effects, base, sim).entry(name)
    par = entry["parameters"][e.parameter]
    lo, hi = par["interval"]
    return {
        "effect": name,
        "truth": value,
        "packing": p,
        "value": par["value"],
        "sd": par["sd"],
        "sd_chi2": par["sd_chi2"],
        "chi2_low": par["low"],
        "chi2_high": par["high"],
        "interval_low": lo,
        "interval_high": hi,
        "sd_packing": par.get("sd_packing"),
        "sd_fingerprint": par.get("sd_fingerprint"),
        "bound": par.get("bound"),
        "widened": bool(par.get("widened_from")),
        "verdict": tested.result["verdict"],
    }


def summary(df: pd.DataFrame) -> str:
    err = df["value"] - df["truth"]
    inside = (df["interval_low"] <= df["truth"]) & (df["truth"] <= df["interval_high"])
    chi2 = (df["chi2_low"] <= df["truth"]) & (df["truth"] <= df["chi2_high"])
    z = err / df["sd"]
    rows = []
    for (name, truth), g in df.groupby(["effect", "truth"], sort=False):
        i = g.index
        rows.append(
            [
                name,
                f"{truth:.4g}",
                str(len(g)),
                f"{g['value'].median():.4g}",
                f"{g['value'].std(ddof=1):.3g}",
                f"{g['sd'].median():.3g}",
                str(int(inside[i].sum())),
                str(int((z[i].abs() <= 1).sum())),
                str(int((z[i].abs() <= 2).sum())),
                str(int(chi2[i].sum())),
                str(int(g["bound"].notna().sum())),
            ]
        )
    n = len(df)
    lines = markdown(
        rows,
        columns=[
            "effect",
            "truth",
            "recordings",
            "median fit",
            "sd of the fits",
            "median reported sd",
            "in the 90 % interval",
            "within 1 sd",
            "within 2 sd",
            "in the chi2 interval",
            "bounds",
        ],
    )
    lines += "\n" + markdown(
        [
            [
                "90 % interval",
                f"{int(inside.sum())} of {n}",
                f"{100 * inside.mean():.0f} %",
                "90 %",
            ],
            [
                "within 1 reported sd",
                f"{int((z.abs() <= 1).sum())} of {n}",
                f"{100 * (z.abs() <= 1).mean():.0f} %",
                "68 %",
            ],
            [
                "within 2 reported sd",
                f"{int((z.abs() <= 2).sum())} of {n}",
                f"{100 * (z.abs() <= 2).mean():.0f} %",
                "95 %",
            ],
            ["chi2 interval alone", f"{int(chi2.sum())} of {n}", f"{100 * chi2.mean():.0f} %", ""],
        ],
        columns=["uncertainty", "truth in it", "share", "if calibrated"],
    )
    return lines


def main(argv=None) -> int:
    from intruder.diagnosis.diagnose import UsageError, parse_settings
    from intruder.decks import deck_names

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--cache", type=Path, required=True, help="the diagnosis cache (where missing drags go)"
    )
    p.add_argument(
        "--prepared", type=Path, help="a prepared set-up, read-only (intruder-diagnose prepare)"
    )
    p.add_argument("--setup", default="calibration")
    p.add_argument(
        "--set",
        action="append",
        default=None,
        help="NAME=VALUE of the set-up (default wire_guide=0)",
    )
    p.add_argument("--out", type=Path, default=Path("runs/fit-coverage"))
    p.add_argument("--cases", choices=["all", "chain"], default="all")
    p.add_argument(
        "--run", action="store_true", help="simulate the drags a case lacks (else it is skipped)"
    )
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument(
        "--results",
        type=Path,
        help="also write the table here, with the command that regenerates it",
    )
    a = p.parse_args(argv)
    try:
        settings = parse_settings(a.set or ["wire_guide=0"], deck_names())
    except UsageError as e:
        p.error(str(e))
    sim = Simulator(
        a.cache,
        a.setup,
        settings,
        a.jobs,
        lambda *x: None,
        shared=[a.prepared] if a.prepared else [],
    )
    a.out.mkdir(parents=True, exist_ok=True)
    rows, skipped = [], []
    for name, value, packings in CASES:
        if a.cases == "chain" and fx.EFFECTS[name].kind != "chain":
            continue
        for pk in packings:
            r = fit_case(sim, name, value, pk, a.out, a.run)
            if r is None:
                skipped.append(f"{name} {value:.4g} p{pk}")
                continue
            rows.append(r)
            print(
                f"fit_coverage: {name} {value:.4g} packing {pk}: fitted {r['value']:.4g} +- {r['sd']:.2g}, "
                f"90 % [{r['interval_low']:.4g}, {r['interval_high']:.4g}]",
                flush=True,
            )
    df = pd.DataFrame(rows)
    df.to_csv(a.out / "coverage.csv", index=False)
    command = " ".join(
        ["benchmarks/fit_coverage.py", "--cache", str(a.cache)]
        + (["--prepared", str(a.prepared)] if a.prepared else [])
        + [
            "--setup",
            a.setup,
            *[x for kv in (a.set or ["wire_guide=0"]) for x in ("--set", kv)],
            "--out",
            str(a.out),
            "--cases",
            a.cases,
        ]
        + (["--run"] if a.run else [])
    )
    text = "\n".join(
        [
            "# Coverage of the fitted values' uncertainty: the own generator, known truth",
            "",
            "Regenerate with:",
            "",
            "```sh",
            command,
            "```",
            "",
            "Recordings of known truth from the model's drags on packings the fit never uses (the "
            "own generator's recording chain), fitted by the diagnosis's stages up to the ranking.",
            "",
            summary(df),
        ]
    )
    if skipped:
        text += f"\n\nNot in the cache, skipped: {', '.join(skipped)}."
    (a.out / "coverage.md").write_text(text + "\n")
    if a.results:
        a.results.parent.mkdir(parents=True, exist_ok=True)
        a.results.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
