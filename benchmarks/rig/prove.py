#!/usr/bin/python3
"""Blind proof of `intruder-diagnose` on independent-rig recordings (docs/rig.md).

    prove.py --recordings DIR [--recordings DIR2 ...] --out OUT [--channels tension|positions|spin]
             [--jobs 1] [--cache C] [--prepared P] [--results FILE]

Stage 1 (blind): every DIR/<channels>/rig_NN.csv of every set goes through
`intruder-diagnose REC --out OUT/diag/<set>/rig_NN --setup calibration --set wire_guide=0
[--set ...from DIR/setup.json] --jobs J`; nothing of the truth is read, and a recording whose
diagnosis.json exists is not diagnosed again. Stage 2: every DIR/truth/manifest.json is read
and OUT/proof.md written (and FILE, with the command that made it): the targets of issue 34
(benchmarks/scoring.py), the confusion matrix, every recording with its fitted value, interval
and error.
"""
from __future__ import annotations

import argparse
import fcntl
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
sys.path.insert(0, str(REPO / "benchmarks"))
import scoring  # noqa: E402

# the installed package's diagnosis, run by this interpreter (a venv's python runs the venv's)
DIAGNOSE = [sys.executable, "-m", "intruder.diagnosis"]

NOT_NAMED = scoring.NOT_NAMED

# does the rig's parameter mean the same as the model's? (and the model value it should fit)
SAME_MEANING = {
    "chain_compliance": (
        True,
        "K/K_chain of a series spring: the same quasi-static K_eff = K K_c/(K + K_c); "
        "the rig's chain also has a 4 g node and a damper (its own mode near 400 Hz)",
    ),
    "drag_ramp": (
        True,
        "time to full speed; the rig's start is a cosine in velocity, the model's uniform "
        "acceleration: both lag a step from the same onset by V t_r / 2 once at speed (the "
        "onset read off the tether channel; the tension-based start is later after the "
        "cosine's gentler rise)",
    ),
    "pulley_friction": (
        True,
        "mu of a capstan, after converting the wrap angle: the rig's pulley turns "
        "the wire by 120 deg, the model assumes 90 deg, so the model should fit "
        "mu x (2 pi/3)/(pi/2) = 4/3 mu (the truth column shows that equivalent)",
    ),
    "rolling_resistance": (
        "rolling_resistance_epsd2",
        "the rig uses LIGGGHTS' epsd2 (elastic rolling spring, torque capped at mu_r R F_n) "
        "from the pour on; the model's rolling resistance has a cdt (constant torque "
        "mu_r R F_n, switched on for the drag only) and an epsd2 variant (settled "
        "with it, as the rig's bed), and the fit picks one: mu_r means the same (the "
        "same law and cap) when the epsd2 variant "
        "is fitted, and is a target only then",
    ),
    "wall_friction": (True, "Coulomb coefficient grain-wall (and intruder-wall)"),
    "intruder_density": (
        True,
        "the intruder's density over the grains' (the rig's grain density is drawn per "
        "recording; the intruder's is that times the ratio)",
    ),
    "intruder_diameter": (
        True,
        "the intruder's diameter over the grains' 25 mm (the rig's grains span 0.90-1.10 of "
        "it in 11 classes, the model's in 5); the rig places the intruder on the poured "
        "lower layer, the model settles its bed around it",
    ),
    "intruder_friction": (
        True,
        "the Coulomb coefficient between the intruder and the grains (with the walls both "
        "keep the grains' wall friction)",
    ),
    "sensor_lowpass": (
        "sensor_lowpass_2nd",
        "the rig's load cell is a 2nd-order Butterworth; the model's low-pass has a "
        "1st-order (RC) and a 2nd-order (Butterworth) variant, and the fit picks "
        "one: f_c means the same (the -3 dB point of the same response) when the "
        "2nd-order variant is fitted, and is a target only then",
    ),
}


def model_equivalent(effect: str, value: float, manifest: dict) -> float:
    if effect == "pulley_friction":
        return value * manifest.get("pulley_wrap_rad", 2 * math.pi / 3) / (math.pi / 2)
    return value


def claim_recording(folder: Path) -> int | None:
    """Claim the diagnosis of one recording: an exclusive lock on folder/claim, held (the file
    descriptor returned) while it is diagnosed, so that two proofs on one set never diagnose one
    recording at once; None when another live process holds it. The lock dies with its process:
    a proof killed mid-diagnosis leaves the file but no lock, and the next proof takes the
    recording over (it has no diagnosis.json and no wall_s.txt)."""
    fd = os.open(folder / "claim", os.O_CREAT | os.O_WRONLY, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def diagnose_all(
    rec_dir: Path,
    out: Path,
    channels: str,
    jobs: int,
    cache: Path | None,
    only: list[str] | None,
    retry: bool = False,
    reverse: bool = False,
    extra: list[str] | None = None,
) -> None:
    """Diagnose every recording of the set `rec_dir` into OUT/diag/<set name>/rig_NN."""
    setup = json.loads((rec_dir / "setup.json").read_text())
    recs = sorted((rec_dir / channels).glob("rig_*.csv"), reverse=reverse)
    if only:
        recs = [r for r in recs if r.stem in only]
    for i, rec in enumerate(recs):
        d = out / "diag" / rec_dir.name / rec.stem
        if (d / "diagnosis.json").exists():
            continue
        if (d / "wall_s.txt").exists() and not retry:  # failed before: reported, not retried
            continue
        args = DIAGNOSE + [
            str(rec),
            "--out",
            str(d),
            "--setup",
            setup["setup"],
            "--jobs",
            str(jobs),
        ]
        for s in setup["diagnose_set"]:
            args += ["--set", s]
        if cache:
            args += ["--cache", str(cache)]
        args += extra or []
        d.mkdir(parents=True, exist_ok=True)
        claim = claim_recording(d)
        if claim is None:  # another proof diagnoses it now
            continue
        if (d / "diagnosis.json").exists() or ((d / "wall_s.txt").exists() and not retry):
            os.close(claim)  # another proof finished it between the look above and the lock
            continue
        try:
            t0 = time.monotonic()
            print(f"prove: [{i + 1}/{len(recs)}] {rec.name} ...", flush=True)
            with open(d / "diagnose.log", "w") as log:
                rc = subprocess.run(args, stdout=log, stderr=subprocess.STDOUT, cwd=REPO).returncode
            wall = time.monotonic() - t0
            (d / "wall_s.txt").write_text(f"{wall:.1f}\n{rc}\n")
        finally:
            os.close(claim)
        tail = (d / "diagnose.log").read_text().strip().splitlines()[-1:] or [""]
        print(f"prove: {rec.name}: exit {rc}, {wall:.0f} s: {tail[0]}", flush=True)


def fitted_parameter(diag: dict) -> dict | None:
    """The fitted parameter's record (value, sd, interval, bound) of a single named effect."""
    for k, v in (diag.get("fitted") or {}).items():
        if (
            isinstance(v, dict)
            and isinstance(v.get("value"), (int, float))
            and k != "K_chain_N_per_m"
        ):
            return v
    return None


def shown_by_model(diag: dict | None, effect: str, true_eq: float | None) -> bool | None:
    """Does the set-up show this recording's effect at the magnitude of its table nearest the
    truth (at least half of the paired drags called)? None when unknown."""
    det = (diag or {}).get("detectability")
    if not det or effect not in SAME_MEANING or not true_eq or true_eq <= 0:
        return None
    same = SAME_MEANING[effect][0]
    pts = [
        x
        for x in det["effects"].get(same if isinstance(same, str) else effect, [])
        if x["value"] > 0
    ]
    if not pts:
        return None
    x = min(pts, key=lambda x: abs(math.log(x["value"] / true_eq)))
    return x["packings"] > 0 and x["calls"] >= 0.5 * x["packings"]


def kind(effect: str) -> str:
    """What a recording hides: null, single (a library effect), pair, or beyond (no effect of the library)."""
    if effect == "none":
        return "null"
    if "+" in effect:
        return "pair"
    return "single" if effect in SAME_MEANING else "beyond"


def shown(diag: dict | None, effect: str, true_eq: float | None) -> str:
    """What the model alone says this recording's effect shows (the diagnosis's
    `detectability`): at the magnitude of its table nearest the truth (on a log scale), in the
    variant whose parameter means the rig's, how many of the paired drags the whole mismatch
    test calls a mismatch. Blank for an effect-free recording or a diagnosis without it."""
    det = (diag or {}).get("detectability")
    if not det or effect not in SAME_MEANING or not true_eq or true_eq <= 0:
        return ""
    same = SAME_MEANING[effect][0]
    pts = [
        x
        for x in det["effects"].get(same if isinstance(same, str) else effect, [])
        if x["value"] > 0
    ]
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


def collect(rec_dirs: list[Path], out: Path) -> list[dict]:
    """One row per recording of the sets: its truth and its diagnosis (benchmarks/scoring.py)."""
    rows = []
    for rec_dir in rec_dirs:
        manifest = json.loads((rec_dir / "truth" / "manifest.json").read_text())
        for name, truth in sorted(manifest["recordings"].items()):
            d = out / "diag" / rec_dir.name / name
            diag = (
                json.loads((d / "diagnosis.json").read_text())
                if (d / "diagnosis.json").exists()
                else None
            )
            wall = (d / "wall_s.txt").read_text().split() if (d / "wall_s.txt").exists() else []
            got = diag["diagnosis"] if diag else ("failed" if wall else "not run")
            effect = truth["effect"]
            par = fitted_parameter(diag) if diag and got == effect else None
            true_eq = (
                model_equivalent(effect, truth["value"], manifest)
                if truth["value"] is not None
                else None
            )
            variant = (diag or {}).get("variant")
            same = effect in SAME_MEANING and SAME_MEANING[effect][0] in (True, variant)
            fv = par["value"] if par else None
            interval = par.get("interval") if par else None
            fb, fa = (diag or {}).get("fit_before"), (diag or {}).get("fit_after")
            rows.append(
                {
                    "name": f"{rec_dir.name}/{name}",
                    "set": rec_dir.name,
                    "manifest": manifest,
                    "record": truth,
                    "truth": effect,
                    "kind": kind(effect),
                    "strength": truth["strength"],
                    "got": got,
                    "variant": variant if variant and variant != got else None,
                    "fitted": fv,
                    "sd": par.get("sd") if par else None,
                    "true_eq": true_eq,
                    "interval": interval,
                    "bound": par.get("bound") if par else None,
                    "same": same,
                    "error": scoring.relative_error(fv, true_eq) if same else None,
                    "in_interval": (interval[0] <= true_eq <= interval[1])
                    if same and interval and true_eq
                    else None,
                    "chi2": (fb["chi2"], fa["chi2"]) if fb and fa else None,
                    "wall": float(wall[0]) if wall else None,
                    "method": (diag or {}).get("method_hash"),
                    "shown": shown_by_model(diag, effect, true_eq),
                    "shown_words": shown(diag, effect, true_eq),
                }
            )
    return rows


def score(rec_dirs: list[Path], out: Path, channels: str, command: str = "") -> tuple[str, dict]:
    """The proof's Markdown table and its counts."""
    rows = collect(rec_dirs, out)
    table, counts = scoring.targets(rows)
    conf = Counter((r["truth"], r["got"]) for r in rows)
    effects = sorted({r["truth"] for r in rows} - {"none"})
    columns = sorted({r["got"] for r in rows} | {"none"})
    sets = ", ".join(
        f"`{d}` ({json.loads((d / 'truth' / 'manifest.json').read_text())['profile']} profile)"
        for d in rec_dirs
    )
    lines = [f"# Independent rig: blind proof of intruder-diagnose ({channels} channels)", ""]
    if command:
        lines += ["Regenerate with:", "", "```sh", command, "```", ""]
    lines += [
        f"Recordings: {sets}, {len(rows)} in all, made by `benchmarks/rig/` (stock LIGGGHTS, its own "
        f"pour, sizes, spring and measuring chain; docs/rig.md). Diagnosed with `--setup calibration "
        f"--set wire_guide=0`; the truth was read only after every diagnosis had been written.",
        "",
        "## Targets (issue 34)",
        "",
        *markdown(table, columns=["target", "measured", ""]).splitlines(),
        "",
    ]
    failed = [r["name"] for r in rows if r["got"] in scoring.UNFINISHED]
    if failed:
        lines += [f"Not diagnosed (failed or not run): {', '.join(failed)}.", ""]
    lines += [
        '`unidentified` and `none` both count as "not named"; a name is wrong when it names anything '
        "the recording does not hide, partly right when it names one of a pair's two and nothing else.",
        "",
        "## Confusion matrix (rows: concealed; columns: diagnosed)",
        "",
        *markdown(
            [[e] + [str(conf[(e, c)]) for c in columns] for e in ["none"] + effects],
            columns=["concealed \\ diagnosed"] + columns,
        ).splitlines(),
    ]
    every = []
    for r in sorted(
        rows, key=lambda r: (r["truth"] != "none", r["truth"], r["strength"], r["name"])
    ):
        t = r["record"]
        if t.get("parts"):
            tv = ", ".join(f"{k} {fmt(v)}" for k, v in t["parts"].items())
        else:
            tv = (
                ""
                if t["value"] is None
                else (
                    fmt(t["value"])
                    + (f" ({fmt(r['true_eq'])})" if r["true_eq"] != t["value"] else "")
                )
            )
        chi = f"{r['chi2'][0]:.0f} -> {r['chi2'][1]:.0f}" if r["chi2"] else ""
        err = f"{100 * r['error']:+.0f} %" if r["error"] is not None else ""
        got = r["got"] + (f" ({r['variant']})" if r["variant"] else "")
        sign = {"lower": "≥ ", "upper": "≤ "}.get(r["bound"], "")
        fitted = sign + fmt(r["fitted"]) + (f" ± {fmt(r['sd'], 2)}" if r["sd"] is not None else "")
        interval = f"{fmt(r['interval'][0])}-{fmt(r['interval'][1])}" if r["interval"] else ""
        inside = {True: "yes", False: "**no**"}.get(r["in_interval"], "")
        every.append(
            [
                r["name"],
                t["effect"],
                t["strength"],
                tv,
                got,
                r.get("outcome", ""),
                fitted,
                interval,
                inside,
                err,
                chi,
                r["shown_words"],
                fmt(r["wall"], 3),
            ]
        )
    lines += [
        "",
        "## Every recording",
        "",
        "`fitted`: the value ± its reported sd (≥ or ≤: a bound, the fit at the edge of its range); "
        "`90 % interval` and `truth in it` where the parameter means the same as the rig's; `model shows it`: "
        "of the model's own paired drags at the tabled magnitude nearest the truth, how many the mismatch "
        "test calls a mismatch (the diagnosis's detectability).",
        "",
        *markdown(
            every,
            columns=[
                "recording",
                "concealed",
                "strength",
                "true value (model-equivalent)",
                "diagnosed",
                "outcome",
                "fitted",
                "90 % interval",
                "truth in it",
                "error",
                "chi2 before -> after (held-out)",
                "model shows it",
                "s",
            ],
        ).splitlines(),
    ]
    meaning = []
    for e in effects:
        if e not in SAME_MEANING:
            continue
        same, why = SAME_MEANING[e]
        meaning.append(
            [e, f"as {same}" if isinstance(same, str) else ("yes" if same else "no"), why]
        )
    nuisance = []
    for r in sorted(rows, key=lambda r: r["name"]):
        n, sd = r["record"]["nuisance"], r["record"]["seeds"]
        nuisance.append(
            [
                r["name"],
                f"{n['weighting']}",
                f"{n['dwell_s']:.2f}",
                f"{n['rho']:.0f}",
                f"{n['dt_over_rayleigh']:.3f}",
                f"{n['lead_in_s']:.3f}",
                f"{n['zero_N']:+.2f}",
                f"{sd['fill1']}, {sd['fill2']}, {sd['sizes']}",
            ]
        )
    lines += [
        "",
        "## Does the rig's parameter mean the same as the model's?",
        "",
        *markdown(meaning, columns=["effect", "same", "why"]).splitlines(),
        "",
        "## Nuisance values of every recording",
        "",
        *markdown(
            nuisance,
            columns=[
                "recording",
                "weighting",
                "dwell s",
                "rho kg/m3",
                "dt / T_Rayleigh",
                "lead-in s",
                "zero N",
                "seeds",
            ],
        ).splitlines(),
    ]
    return "\n".join(lines) + "\n", counts


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--recordings",
        type=Path,
        required=True,
        action="append",
        help="a set made by make_recordings.py (repeat for several)",
    )
    p.add_argument("--out", type=Path, required=True)
    p.add_argument(
        "--channels",
        choices=["tension", "positions", "spin"],
        default="tension",
        help="which copy of the recordings: the tension alone, with the encoders, or "
        "with the encoders and the gyroscope",
    )
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--cache", type=Path, help="diagnosis cache (default: the diagnosis's own)")
    p.add_argument(
        "--prepared", type=Path, help="a prepared set-up, read-only (intruder-diagnose prepare)"
    )
    p.add_argument(
        "--results",
        type=Path,
        help="also write the table here, with the command that regenerates it, and its "
        "counts beside it (FILE with .json: what benchmarks/diagnosis_results.py reads)",
    )
    p.add_argument("--only", help="comma-separated recording names")
    p.add_argument(
        "--score-only", action="store_true", help="write the table from what is diagnosed"
    )
    p.add_argument(
        "--retry",
        action="store_true",
        help="diagnose again the recordings whose diagnosis failed or was interrupted",
    )
    p.add_argument(
        "--diagnose-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="passed on to intruder-diagnose (repeat; e.g. --diagnose-arg=--seeds --diagnose-arg=8)",
    )
    p.add_argument(
        "--reverse",
        action="store_true",
        help="take the recordings in reverse order (a second proof process on the same set)",
    )
    a = p.parse_args(argv)
    for d in a.recordings:
        for need in ("setup.json", a.channels):
            if not (d / need).exists():
                p.error(f"{d / need}: missing (make it with make_recordings.py)")
    a.out.mkdir(parents=True, exist_ok=True)
    extra = a.diagnose_arg + (["--prepared", str(a.prepared)] if a.prepared else [])
    if not a.score_only:
        for d in a.recordings:
            diagnose_all(
                d,
                a.out,
                a.channels,
                a.jobs,
                a.cache,
                a.only.split(",") if a.only else None,
                a.retry,
                a.reverse,
                extra,
            )
    command = " ".join(
        [
            "benchmarks/rig/prove.py",
            *[x for d in a.recordings for x in ("--recordings", str(d))],
            "--out",
            str(a.out),
            "--channels",
            a.channels,
        ]
        + (["--cache", str(a.cache)] if a.cache else [])
        + (["--prepared", str(a.prepared)] if a.prepared else [])
        + [f"--diagnose-arg={x}" for x in a.diagnose_arg]
    )
    table, counts = score(a.recordings, a.out, a.channels, command)
    (a.out / "proof.md").write_text(table)
    manifests = [json.loads((d / "truth" / "manifest.json").read_text()) for d in a.recordings]
    summary = json.dumps(
        {
            "generator": "rig",
            "channels": a.channels,
            "profile": "+".join(m["profile"] for m in manifests),
            "recordings": sum(len(m["recordings"]) for m in manifests),
            **counts,
        },
        indent=1,
    )
    (a.out / "summary.json").write_text(summary)
    if a.results:  # the table and its counts (benchmarks/diagnosis_results.py reads them)
        a.results.parent.mkdir(parents=True, exist_ok=True)
        a.results.write_text(table)
        a.results.with_suffix(".json").write_text(summary)
    print(f"prove: {a.out / 'proof.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
