#!/usr/bin/python3
"""Blind proof of `intruder-diagnose` on independent-rig recordings (docs/rig.md).

    prove.py --recordings DIR --out OUT [--channels tension|positions|spin] [--jobs 1] [--cache C]

Stage 1 (blind): every DIR/<channels>/rig_NN.csv goes through
`intruder-diagnose REC --out OUT/diag/rig_NN --setup calibration --set wire_guide=0
[--set ...from DIR/setup.json] --jobs J`; nothing of the truth is read, and a recording whose
diagnosis.json exists is not diagnosed again. Stage 2: DIR/truth/manifest.json is read and
OUT/proof.md written: the confusion matrix, every recording with its fitted value and error,
and the targets of issue #12.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

from intruder.tables import markdown

REPO = Path(__file__).resolve().parents[2]
# the installed package's diagnosis, run by this interpreter (a venv's python runs the venv's)
DIAGNOSE = [sys.executable, "-m", "intruder.diagnosis"]

NOT_NAMED = {"none", "unidentified"}

# does the rig's parameter mean the same as the model's? (and the model value it should fit)
SAME_MEANING = {
    "chain_compliance": (True, "K/K_chain of a series spring: the same quasi-static K_eff = K K_c/(K + K_c); "
                               "the rig's chain also has a 4 g node and a damper (its own mode near 400 Hz)"),
    "drag_ramp": (True, "time to full speed; the rig's start is a cosine in velocity, the model's uniform "
                        "acceleration: both lag a step from the same onset by V t_r / 2 once at speed (the "
                        "onset read off the tether channel; the tension-based start is later after the "
                        "cosine's gentler rise)"),
    "pulley_friction": (True, "mu of a capstan, after converting the wrap angle: the rig's pulley turns "
                              "the wire by 120 deg, the model assumes 90 deg, so the model should fit "
                              "mu x (2 pi/3)/(pi/2) = 4/3 mu (the truth column shows that equivalent)"),
    "rolling_resistance": ("rolling_resistance_epsd2",
                           "the rig uses LIGGGHTS' epsd2 (elastic rolling spring, torque capped at mu_r R F_n) "
                           "from the pour on; the model's rolling resistance has a cdt (constant torque "
                           "mu_r R F_n, switched on for the drag only) and an epsd2 variant (settled "
                           "with it, as the rig's bed), and the fit picks one: mu_r means the same (the same law and cap) when the epsd2 variant "
                           "is fitted, and is a target only then"),
    "wall_friction": (True, "Coulomb coefficient grain-wall (and intruder-wall)"),
    "intruder_density": (True, "the intruder's density over the grains' (the rig's grain density is drawn per "
                               "recording; the intruder's is that times the ratio)"),
    "intruder_diameter": (True, "the intruder's diameter over the grains' 25 mm (the rig's grains span 0.90-1.10 of "
                                "it in 11 classes, the model's in 5); the rig places the intruder on the poured "
                                "lower layer, the model settles its bed around it"),
    "intruder_friction": (True, "the Coulomb coefficient between the intruder and the grains (with the walls both "
                                "keep the grains' wall friction)"),
    "sensor_lowpass": ("sensor_lowpass_2nd", "the rig's load cell is a 2nd-order Butterworth; the model's low-pass has a "
                                    "1st-order (RC) and a 2nd-order (Butterworth) variant, and the fit picks "
                                    "one: f_c means the same (the -3 dB point of the same response) when the "
                                    "2nd-order variant is fitted, and is a target only then"),
}


def model_equivalent(effect: str, value: float, manifest: dict) -> float:
    if effect == "pulley_friction":
        return value * manifest.get("pulley_wrap_rad", 2 * math.pi / 3) / (math.pi / 2)
    return value


def diagnose_all(rec_dir: Path, out: Path, channels: str, jobs: int, cache: Path | None,
                 only: list[str] | None, retry: bool = False, reverse: bool = False,
                 extra: list[str] | None = None) -> None:
    setup = json.loads((rec_dir / "setup.json").read_text())
    recs = sorted((rec_dir / channels).glob("rig_*.csv"), reverse=reverse)
    if only:
        recs = [r for r in recs if r.stem in only]
    for i, rec in enumerate(recs):
        d = out / "diag" / rec.stem
        if (d / "diagnosis.json").exists():
            continue
        if (d / "wall_s.txt").exists() and not retry:   # failed before: reported, not retried
            continue
        args = DIAGNOSE + [str(rec), "--out", str(d), "--setup", setup["setup"], "--jobs", str(jobs)]
        for s in setup["diagnose_set"]:
            args += ["--set", s]
        if cache:
            args += ["--cache", str(cache)]
        args += extra or []
        d.mkdir(parents=True, exist_ok=True)
        try:   # claimed: two proofs on one set (disjoint or not) never diagnose one recording twice
            os.close(os.open(d / "claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            if not retry:
                continue
        t0 = time.monotonic()
        print(f"prove: [{i + 1}/{len(recs)}] {rec.name} ...", flush=True)
        with open(d / "diagnose.log", "w") as log:
            rc = subprocess.run(args, stdout=log, stderr=subprocess.STDOUT, cwd=REPO).returncode
        wall = time.monotonic() - t0
        (d / "wall_s.txt").write_text(f"{wall:.1f}\n{rc}\n")
        tail = (d / "diagnose.log").read_text().strip().splitlines()[-1:] or [""]
        print(f"prove: {rec.name}: exit {rc}, {wall:.0f} s: {tail[0]}", flush=True)


def fitted_value(diag: dict) -> float | None:
    for k, v in (diag.get("fitted") or {}).items():
        if isinstance(v, dict) and isinstance(v.get("value"), (int, float)) and k != "K_chain_N_per_m":
            return float(v["value"])
    return None


def fitted_sd(diag: dict) -> float | None:
    """The reported uncertainty of the fitted value (sd_chi2 and sd_fingerprint combined)."""
    for k, v in (diag.get("fitted") or {}).items():
        if isinstance(v, dict) and isinstance(v.get("value"), (int, float)) and k != "K_chain_N_per_m":
            sd = v.get("sd")
            return float(sd) if isinstance(sd, (int, float)) and math.isfinite(sd) else None
    return None


def shown(diag: dict | None, effect: str, true_eq: float | None) -> str:
    """What the model alone says this recording's effect shows (the diagnosis's
    `detectability`): at the magnitude of its table nearest the truth (on a log scale), in the
    variant whose parameter means the rig's, how many of the paired drags the whole mismatch
    test calls a mismatch. Blank for an effect-free recording or a diagnosis without it."""
    det = (diag or {}).get("detectability")
    if not det or effect == "none" or not true_eq or true_eq <= 0:
        return ""
    same = SAME_MEANING[effect][0]
    pts = [x for x in det["effects"].get(same if isinstance(same, str) else effect, []) if x["value"] > 0]
    if not pts:
        return ""
    x = min(pts, key=lambda x: abs(math.log(x["value"] / true_eq)))
    return f"{x['calls']}/{x['packings']} at {fmt(x['value'])}"


def fmt(x, nd=3) -> str:
    if x is None:
        return ""
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return f"{x:.{nd}g}"


def score(rec_dir: Path, out: Path, channels: str) -> str:
    manifest = json.loads((rec_dir / "truth" / "manifest.json").read_text())
    rows, conf = [], Counter()
    for name, truth in sorted(manifest["recordings"].items()):
        d = out / "diag" / name
        diag = json.loads((d / "diagnosis.json").read_text()) if (d / "diagnosis.json").exists() else None
        wall = (d / "wall_s.txt").read_text().split() if (d / "wall_s.txt").exists() else []
        got = diag["diagnosis"] if diag else ("failed" if wall else "not run")
        conf[(truth["effect"], got)] += 1
        fv = fitted_value(diag) if diag and got not in NOT_NAMED else None
        fsd = fitted_sd(diag) if fv is not None else None
        true_eq = (model_equivalent(truth["effect"], truth["value"], manifest)
                   if truth["value"] is not None else None)
        err = (fv - true_eq) / true_eq if (fv is not None and true_eq and got == truth["effect"]) else None
        fb, fa = (diag or {}).get("fit_before"), (diag or {}).get("fit_after")
        variant = (diag or {}).get("variant")
        rows.append({"name": name, "truth": truth, "got": got, "fitted": fv, "true_eq": true_eq,
                     "sd": fsd, "z": (fv - true_eq) / fsd if err is not None and fsd else None,
                     "variant": variant if variant and variant != got else None,
                     "error": err, "chi2": (fb["chi2"], fa["chi2"]) if fb and fa else None,
                     "wall": float(wall[0]) if wall else None,
                     "shown": shown(diag, truth["effect"], true_eq),
                     "mismatch": (diag or {}).get("mismatch")})

    effects = sorted({r["truth"]["effect"] for r in rows} - {"none"})
    columns = sorted({r["got"] for r in rows} | {"none"})
    lines = [f"# Independent rig: blind proof of intruder-diagnose ({channels} channel)", "",
             f"Recordings: `{rec_dir}` ({manifest['profile']} profile, {len(rows)} recordings, box "
             f"{manifest['box_x']} m, stop at x = {manifest['x_stop']} m), made by `benchmarks/rig/` "
             f"(stock LIGGGHTS, its own pour, sizes, spring and measuring chain; docs/rig.md). "
             f"Diagnosed with `--setup calibration --set wire_guide=0`; the truth was read only "
             f"after every diagnosis had been written.", ""]

    def frac(a, b):
        return f"{a} of {b}" + (f" ({100 * a / b:.1f} %)" if b else "")

    # the targets count the recordings that were diagnosed; failed or not run ones are listed
    done = [r for r in rows if r["got"] not in ("failed", "not run")]
    plain = [r for r in done if r["truth"]["strength"] == "plain"]
    subtle = [r for r in done if r["truth"]["strength"] == "subtle"]
    nulls = [r for r in done if r["truth"]["effect"] == "none"]
    p_ok = sum(r["got"] == r["truth"]["effect"] for r in plain)
    s_wrong = sum(r["got"] not in NOT_NAMED and r["got"] != r["truth"]["effect"] for r in subtle)
    s_right = sum(r["got"] == r["truth"]["effect"] for r in subtle)
    n_ok = sum(r["got"] in NOT_NAMED for r in nulls)
    named_right = [r for r in done if r["truth"]["effect"] != "none" and r["got"] == r["truth"]["effect"]]
    # a parameter means the same always (True) or only when the named variant was fitted
    same = [r for r in named_right if SAME_MEANING[r["truth"]["effect"]][0] in (True, r["variant"])]
    within = sum(abs(r["error"]) <= 0.25 for r in same if r["error"] is not None)
    with_sd = [r for r in same if r["z"] is not None]
    covered = sum(abs(r["z"]) <= 2 for r in with_sd)
    better = sum(r["chi2"] is not None and r["chi2"][1] < r["chi2"][0]
                 for r in done if r["got"] not in NOT_NAMED)
    named = sum(r["got"] not in NOT_NAMED for r in done)
    failed = [r["name"] for r in rows if r["got"] in ("failed", "not run")]

    def verdict(ok, n=1):
        return "n/a (none in the set)" if n == 0 else ("**met**" if ok else "**not met**")

    targets = [["plain magnitudes: right effect named in >= 5 of 6", frac(p_ok, len(plain)),
                verdict(p_ok >= math.ceil(5 / 6 * len(plain)), len(plain))],
               ["subtle magnitudes: a wrong name on <= 10 %",
                f"{frac(s_wrong, len(subtle))} wrong ({s_right} right, the rest not named)",
                verdict(s_wrong <= 0.10 * len(subtle), len(subtle))],
               ["effect-free: no effect named on >= 95 %", frac(n_ok, len(nulls)),
                verdict(n_ok >= 0.95 * len(nulls), len(nulls))],
               ["named effects fit better on held-out packings than the baseline",
                f"{frac(better, named)} (chi2 after < before)", verdict(better == named, named)],
               ["fitted within 25 % where the parameter means the same",
                f"{frac(within, len(same))} of those named right", verdict(within == len(same), len(same))],
               ["(not a target) the truth within 2 reported sd of the fitted value",
                f"{frac(covered, len(with_sd))} of those named right", ""]]
    lines += ["## Targets (issue #12)", "",
              f"Diagnosed: {len(done)} of {len(rows)} recordings ({len(plain)} plain, {len(subtle)} subtle, "
              f"{len(nulls)} effect-free).", "",
              *markdown(targets, columns=["target", "measured", ""]).splitlines(), ""]
    if failed:
        lines += [f"Not diagnosed (failed or not run): {', '.join(failed)}.", ""]
    lines += ["`unidentified` and `none` both count as \"not named\".", "",
              "## Confusion matrix (rows: concealed; columns: diagnosed)", "",
              *markdown([[e] + [str(conf[(e, c)]) for c in columns] for e in ["none"] + effects],
                        columns=["concealed \\ diagnosed"] + columns).splitlines()]
    every = []
    order = sorted(rows, key=lambda r: (r["truth"]["effect"] != "none", r["truth"]["effect"],
                                        r["truth"]["strength"], r["name"]))
    for r in order:
        t = r["truth"]
        tv = "" if t["value"] is None else (fmt(t["value"]) + (f" ({fmt(r['true_eq'])})"
                                                               if r["true_eq"] != t["value"] else ""))
        chi = f"{r['chi2'][0]:.0f} -> {r['chi2'][1]:.0f}" if r["chi2"] else ""
        err = f"{100 * r['error']:+.0f} %" if r["error"] is not None else ""
        got = r["got"] + (f" ({r['variant']})" if r["variant"] else "")
        fitted = fmt(r["fitted"]) + (f" ± {fmt(r['sd'], 2)}" if r["sd"] is not None else "")
        every.append([r["name"], t["effect"], t["strength"], tv, got, fitted, err,
                      f"{r['z']:+.1f}" if r["z"] is not None else "", chi, r["shown"], fmt(r["wall"], 3)])
    lines += ["", "## Every recording", "",
              "`fitted`: the value ± its reported sd (the recording's packing scatter, the fingerprint's "
              "sampling noise and the recording's measurement error combined); `(fit - truth) / sd`: where the parameter means the same as the rig's; "
              "`model shows it`: of the model's own paired drags at the tabled magnitude nearest the truth, how many "
              "the mismatch test calls a mismatch (the diagnosis's detectability: the model's drags alone, the "
              "recording setting only the duration and sampling compared).", "",
              *markdown(every, columns=["recording", "concealed", "strength", "true value (model-equivalent)",
                                        "diagnosed", "fitted", "error", "(fit - truth) / sd",
                                        "chi2 before -> after (held-out)", "model shows it", "s"]).splitlines()]
    meaning = []
    for e in effects:
        s, why = SAME_MEANING[e]
        meaning.append([e, f"as {s}" if isinstance(s, str) else ("yes" if s else "no"), why])
    nuisance = []
    for r in sorted(rows, key=lambda r: r["name"]):
        n, sd = r["truth"]["nuisance"], r["truth"]["seeds"]
        nuisance.append([r["name"], f"{n['weighting']}", f"{n['dwell_s']:.2f}", f"{n['rho']:.0f}",
                         f"{n['dt_over_rayleigh']:.3f}", f"{n['lead_in_s']:.3f}", f"{n['zero_N']:+.2f}",
                         f"{sd['fill1']}, {sd['fill2']}, {sd['sizes']}"])
    lines += ["", "## Does the rig's parameter mean the same as the model's?", "",
              *markdown(meaning, columns=["effect", "same", "why"]).splitlines(),
              "", "## Nuisance values of every recording", "",
              *markdown(nuisance, columns=["recording", "weighting", "dwell s", "rho kg/m3", "dt / T_Rayleigh",
                                           "lead-in s", "zero N", "seeds"]).splitlines()]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recordings", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--channels", choices=["tension", "positions", "spin"], default="tension",
                   help="which copy of the recordings: the tension alone, with the encoders, or with the encoders and the gyroscope")
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--cache", type=Path, help="diagnosis cache (default: the diagnosis's own)")
    p.add_argument("--only", help="comma-separated recording names")
    p.add_argument("--score-only", action="store_true", help="write the table from what is diagnosed")
    p.add_argument("--retry", action="store_true",
                   help="diagnose again the recordings whose diagnosis failed or was interrupted")
    p.add_argument("--diagnose-arg", action="append", default=[], metavar="ARG",
                   help="passed on to intruder-diagnose (repeat; e.g. --diagnose-arg=--seeds --diagnose-arg=8)")
    p.add_argument("--reverse", action="store_true",
                   help="take the recordings in reverse order (a second proof process on the same set)")
    a = p.parse_args(argv)
    for need in ("setup.json", a.channels):
        if not (a.recordings / need).exists():
            p.error(f"{a.recordings / need}: missing (make it with make_recordings.py)")
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.score_only:
        diagnose_all(a.recordings, a.out, a.channels, a.jobs, a.cache,
                     a.only.split(",") if a.only else None, a.retry, a.reverse, a.diagnose_arg)
    table = score(a.recordings, a.out, a.channels)
    (a.out / "proof.md").write_text(table)
    print(f"prove: {a.out / 'proof.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
