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

The full profile also hides the intruder's own density, diameter and friction (plain and
subtle), two effects at once (a chain compliance and a low-pass) and a bed settled denser than
the model's (``dense 1``: no effect of the library names it).

Writes OUT/proof.md (the targets of issue 34, benchmarks/scoring.py, the confusion table, every
recording with its fitted value, 90 % interval and error, the cost), OUT/proof.json and
OUT/summary.json; with ``--results FILE`` the table there too, with the command that
regenerates it.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pandas as pd

from intruder.diagnosis import diagnose as dg
from intruder.diagnosis import effects as fx
from intruder.diagnosis.chain import as_recorded
from intruder.diagnosis.ensemble import FINGERPRINT_PACKINGS, HELDOUT
from intruder.diagnosis.simulator import Simulator
from intruder.schema import SPIN
from intruder.tables import markdown

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scoring  # noqa: E402

NOISE_N = 0.3
SPIN_NOISE = 0.6  # [rad/s]
POSITION_NOISE = 3e-5  # [m], each encoder


def case(
    items,
    strength: str,
    name: str | None = None,
    truth: str | None = None,
    deck: dict | None = None,
) -> dict:
    """One recording of the plan: the effects it hides [(effect, value)], its strength, its
    name (default effect_value), what the diagnosis should name (default the effects' physics)
    and deck variables of physics outside the library (then `truth` names it)."""
    return {
        "items": list(items),
        "strength": strength,
        "deck": dict(deck or {}),
        "name": name or "+".join(f"{e}_{v:g}" for e, v in items),
        "truth": truth or "+".join(fx.EFFECTS[e].physics for e, _ in items),
    }


PROFILES = {
    # the paper's calibration box pulled along x (the independent rig's set-up, benchmarks/rig/,
    # so that both generators are diagnosed against the same baseline); nine effects at a plain
    # and a subtle magnitude (the intruder's own density, diameter and friction among them), two
    # at once, a bed settled denser than the model's (no effect of the library), ten nulls
    "full": {
        "settings": {"wire_guide": "0"},
        "seeds": 12,
        "max_seeds": 20,
        "nulls": 10,
        "effects": None,
        "cases": [
            case([(e, v)], "plain")
            for e, v in (
                ("chain_compliance", 1.5),
                ("drag_ramp", 0.2),
                ("pulley_friction", 0.3),
                ("rolling_resistance", 0.25),
                ("wall_friction", 0.8),
                ("sensor_lowpass", 10.0),
                ("intruder_density", 0.4),
                ("intruder_diameter", 1.7),
                ("intruder_friction", 0.1),
            )
        ]
        + [
            case([(e, v)], "subtle")
            for e, v in (
                ("chain_compliance", 0.5),
                ("drag_ramp", 0.08),
                ("pulley_friction", 0.12),
                ("rolling_resistance", 0.1),
                ("wall_friction", 0.45),
                ("sensor_lowpass", 40.0),
                ("intruder_density", 0.75),
                ("intruder_diameter", 1.25),
                ("intruder_friction", 0.6),
            )
        ]
        + [
            case([("chain_compliance", 1.2), ("sensor_lowpass", 25.0)], ""),
            case([], "", "dense_bed", "dense_bed", {"dense": 1, "prepare": "dense"}),
        ],
    },
    # CI: a shorter box (0.6 m, stop at 0.5 m), four effects searched, three recordings with effects,
    # the diagnosis's default 12 packings (8 fit packings; with 8 packings, 4 fit packings, on which
    # this 40 Hz low-pass was fitted at 13 Hz and the rig's 6.5 Hz one at 4.1 Hz)
    "ci": {
        "settings": {"box_x": "0.6", "x_stop_m": "0.5", "wire_guide": "0"},
        "seeds": 12,
        "max_seeds": 12,
        "nulls": 2,
        "effects": ["sensor_lowpass", "pulley_friction", "drag_ramp", "chain_compliance"],
        "cases": [
            case([(e, v)], "plain")
            for e, v in (("sensor_lowpass", 40.0), ("pulley_friction", 0.35), ("drag_ramp", 0.2))
        ],
    },
}


def make_recording(
    series: pd.DataFrame,
    path: Path,
    rng: np.random.Generator,
    effect: fx.Effect | None = None,
    value: float | None = None,
    spin: bool = False,
    positions: bool = False,
    chain: list | None = None,
) -> dict:
    """A recording of `series`: its measuring-chain effects (`effect` at `value`, or `chain`
    [(effect, value)]; deck effects are in the drag already), a drawn rate, lead-in, zero and
    noise; with `spin` and `positions` those channels through this generator's own sensors."""
    rate = float(rng.choice([500.0, 1000.0, 2000.0]))
    lead = float(rng.uniform(0.05, 0.3))
    zero = float(rng.uniform(0.5, 3.0))
    duration = float(series["time_s"].iloc[-1])
    t = np.arange(0.0, lead + duration, 1.0 / rate)
    if chain is None:
        chain = [(effect, value)] if effect is not None else []
    chain = [(e, v) for e, v in chain if e.kind == "chain"]
    drag = as_recorded(series, np.clip(t - lead, 0.0, None), 0.0, 0, chain)
    drag[t < lead] = 0.0
    f = zero + drag + rng.normal(0.0, NOISE_N, len(t))
    columns = {"time_s": t, "tension_N": f}
    cond = {"rate_hz": rate, "lead_s": lead, "zero_N": zero}
    if spin:
        bias = float(rng.uniform(-0.5, 0.5))
        w = np.where(t < lead, 0.0, np.interp(t - lead, series["time_s"], series[SPIN], left=0.0))
        columns[SPIN] = w + bias + rng.normal(0.0, SPIN_NOISE, len(t))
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
    diagnosis with an empty cache needs: the baseline settles and drags, the fingerprint drags
    (and the settles of the effects that act from the pour on), and the gate's reruns (at most
    the best, the runner-up and a pair on HELDOUT packings each, costed at the mean baseline
    drag). A run the cache does not hold (a failed edge) is left out."""

    def wall(folder: Path | None) -> float:
        if folder is None:
            return 0.0
        m = json.loads((folder / "meta.json").read_text())
        return float(m["wall_time_s"]) * int(m.get("ranks", 1))

    base = sim.base_settings()
    settles = [wall(sim.finished_packing(p)) for p in range(seeds)]
    drags = [wall(sim.finished_drag(p, {})) for p in range(seeds)]
    fps, prepared = [], set()
    for e in (fx.EFFECTS[n] for n in (effect_names or fx.EFFECTS)):
        if e.kind != "deck":
            continue
        for m in e.magnitudes + e.prior_edges:
            v = e.variables(m, base)
            names = [x for x in str(v.get("prepare", "")).split(",") if x]
            for p in range(FINGERPRINT_PACKINGS):
                fps.append(wall(sim.finished_drag(p, v)))
                if names and (p, str(sorted((n, v[n]) for n in names))) not in prepared:
                    prepared.add((p, str(sorted((n, v[n]) for n in names))))
                    settles.append(wall(sim.finished_packing(p, {n: v[n] for n in names})))
    refit = 3 * HELDOUT * (sum(drags) / len(drags))
    total = sum(settles) + sum(drags) + sum(fps) + refit
    return {
        "settles_s": sum(settles),
        "baseline_drags_s": sum(drags),
        "fingerprint_drags_s": sum(fps),
        "n_fingerprint_drags": len(fps),
        "n_settles": len(settles),
        "refit_s": refit,
        "core_s": total,
    }


def deck_of(c: dict, base: dict) -> dict:
    """The drag's deck variables for case `c`: its deck effects' and its own."""
    return fx.deck_of(
        [(fx.EFFECTS[e], v) for e, v in c["items"] if fx.EFFECTS[e].kind == "deck"], base, c["deck"]
    )


def nearest_shown(res: dict, effect: str, value: float) -> bool | None:
    """Does the set-up show `effect` at the magnitude of its table nearest `value` (half of the
    paired drags called, the diagnosis's detectability)? None when unknown."""
    pts = [
        x
        for x in (res.get("detectability") or {}).get("effects", {}).get(effect, [])
        if x["value"] and math.isfinite(x["value"]) and x["value"] > 0
    ]
    if not pts or not value:
        return None
    x = min(pts, key=lambda x: abs(math.log(x["value"] / value)))
    return x["packings"] > 0 and x["calls"] >= 0.5 * x["packings"]


def score_row(c: dict, res: dict) -> dict:
    """A scoring row (benchmarks/scoring.py) of case `c` and its diagnosis `res`."""
    got = res["diagnosis"]
    items = c["items"]
    kind = (
        "null"
        if not items and not c["deck"]
        else ("beyond" if c["deck"] and not items else ("pair" if len(items) > 1 else "single"))
    )
    row = {
        "truth": c["truth"] if kind != "null" else "none",
        "kind": kind,
        "strength": c["strength"],
        "got": got,
        "chi2": (res["fit_before"]["chi2"], res["fit_after"]["chi2"])
        if res["fit_before"] and res["fit_after"]
        else None,
    }
    if kind == "single":
        e, v = fx.EFFECTS[items[0][0]], items[0][1]
        par = res["fitted"].get(e.parameter, {}) if got == e.physics else {}
        row.update(
            {
                "value": v,
                "shown": nearest_shown(res, e.name, v),
                "same": res.get("variant") == e.name,
                "fitted": par.get("value"),
                "sd": par.get("sd"),
                "interval": par.get("interval"),
                "bound": par.get("bound"),
            }
        )
        if row["same"] and row["fitted"] is not None:
            row["error"] = scoring.relative_error(row["fitted"], v)
            row["in_interval"] = (
                bool(par.get("interval")) and par["interval"][0] <= v <= par["interval"][1]
                if par.get("interval")
                else None
            )
    return row


def table(
    name_rows: list[tuple[str, dict]], title: str, command: str, cost: str
) -> tuple[str, dict]:
    rows = [r for _, r in name_rows]
    targets, counts = scoring.targets(rows)
    labels = sorted({r["got"] for r in rows} | {"none"})
    truths = sorted({r["truth"] for r in rows})
    confusion = [
        [t] + [str(sum(r["truth"] == t and r["got"] == g for r in rows)) for g in labels]
        for t in truths
    ]

    def fmt(v, spec):
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)

    every = []
    for name, r in name_rows:
        sign = {"lower": "≥ ", "upper": "≤ "}.get(r.get("bound"), "")
        fitted = (
            sign
            + fmt(r.get("fitted"), ".3g")
            + (f" ± {r['sd']:.2g}" if r.get("sd") is not None else "")
            if r.get("fitted") is not None
            else ""
        )
        iv = r.get("interval")
        every.append(
            [
                name,
                r["truth"],
                r["strength"],
                r["got"],
                r.get("outcome", ""),
                fitted,
                f"{iv[0]:.3g}-{iv[1]:.3g}" if iv else "",
                {True: "yes", False: "**no**"}.get(r.get("in_interval"), ""),
                fmt(r.get("error"), "+.0%"),
                f"{r['chi2'][0]:.0f} -> {r['chi2'][1]:.0f}" if r.get("chi2") else "",
                f"{r['wall_s']:.0f}",
            ]
        )
    lines = [
        f"# {title}",
        "",
        "Regenerate with:",
        "",
        "```sh",
        command,
        "```",
        "",
        "## Targets (issue 34)",
        "",
        *markdown(targets, columns=["target", "measured", ""]).splitlines(),
        "",
        '`unidentified` and `none` both count as "not named"; a name is wrong when it names anything '
        "the recording does not hide, partly right when it names one of a pair's two and nothing else.",
        "",
        "## Confusion table (rows: concealed; columns: diagnosed)",
        "",
        *markdown(confusion, columns=["concealed \\ diagnosed"] + labels).splitlines(),
        "",
        "## Every recording",
        "",
        "`fitted`: the value ± its reported sd (≥ or ≤: a bound, the fit at the edge of its range), scored "
        "where the variant fitted is the one concealed.",
        "",
        *markdown(
            every,
            columns=[
                "recording",
                "concealed",
                "strength",
                "diagnosed",
                "outcome",
                "fitted",
                "90 % interval",
                "truth in it",
                "error",
                "chi2 before -> after",
                "s",
            ],
        ).splitlines(),
        "",
        "## Cost",
        "",
        cost,
    ]
    return "\n".join(lines) + "\n", counts


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profile", choices=sorted(PROFILES), default="ci")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--cache", type=Path, help="simulation cache (default OUT/cache)")
    p.add_argument(
        "--prepared", type=Path, help="a prepared set-up, read-only (intruder-diagnose prepare)"
    )
    p.add_argument(
        "--results",
        type=Path,
        help="also write the table here, with the command that regenerates it, and its "
        "counts beside it (FILE with .json: what benchmarks/diagnosis_results.py reads)",
    )
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument(
        "--seed", type=int, default=20261213, help="random seed of the recording conditions"
    )
    p.add_argument("--only", help="comma-separated recording names (a part of the plan)")
    p.add_argument(
        "--spin", action="store_true", help="the recordings carry the intruder's spin too"
    )
    p.add_argument(
        "--positions",
        action="store_true",
        help="the recordings carry the tether's and the intruder's positions too",
    )
    a = p.parse_args(argv)
    prof = PROFILES[a.profile]
    cache = a.cache or a.out / "cache"
    sim = Simulator(
        cache, "calibration", prof["settings"], a.jobs, shared=[a.prepared] if a.prepared else []
    )
    base = sim.base_settings()
    # the recordings: nulls, then the cases, each on a packing of its own (100 and up, 200 and up)
    plan = [(f"null_{i}", case([], ""), 100 + i) for i in range(prof["nulls"])]
    plan += [(c["name"], c, 200 + i) for i, c in enumerate(prof["cases"])]
    if a.only:
        plan = [x for x in plan if x[0] in a.only.split(",")]
    t0 = time.monotonic()
    jobs = [(pk, deck_of(c, base)) for _, c, pk in plan]
    print(
        f"bench_diagnose: {len(plan)} recordings; simulating them ({len(jobs)} drags)", flush=True
    )
    series = sim.drags(jobs)
    t_recordings = time.monotonic() - t0
    name_rows, rows_json = [], []
    for (name, c, pk), s in zip(plan, series):
        path = a.out / "recordings" / f"{name}.csv"
        side = path.with_suffix(".json")
        if path.exists() and side.exists():
            cond = json.loads(side.read_text())
        else:  # the recording conditions drawn per recording name: the same with --only
            cond = make_recording(
                s,
                path,
                np.random.default_rng([a.seed, zlib.crc32(name.encode())]),
                spin=a.spin,
                positions=a.positions,
                chain=[(fx.EFFECTS[e], v) for e, v in c["items"]],
            )
            side.write_text(json.dumps(cond))
        t1 = time.monotonic()
        done = a.out / "diagnoses" / name / "diagnosis.json"
        if done.exists() and done.stat().st_mtime > path.stat().st_mtime:
            res = json.loads(done.read_text())  # resumed: diagnosed before
        else:
            res = dg.diagnose(
                path,
                a.out / "diagnoses" / name,
                "calibration",
                prof["settings"],
                prof["seeds"],
                a.jobs,
                prof["effects"],
                cache,
                log=lambda *x: None,
                max_seeds=prof["max_seeds"],
                sim=sim,
            )
        row = score_row(c, res)
        # a resumed diagnosis's wall time is the one it recorded when it ran
        row["wall_s"] = (res.get("timing") or {}).get("total_s", time.monotonic() - t1)
        row["method"] = res.get("method_hash")
        name_rows.append((name, row))
        rows_json.append(
            {
                "recording": name,
                "packing": pk,
                **cond,
                **row,
                "mismatch": res["mismatch"],
                "diagnosis": res["diagnosis"],
                "fitted_all": res["fitted"],
            }
        )
        print(
            f"  {name:36s} -> {row['got']:24s} {row.get('fitted') or ''}, {row['wall_s']:.0f} s",
            flush=True,
        )
    cost = fresh_cost(sim, prof["seeds"], prof["effects"])
    cost_words = (
        f"Recordings simulated in {t_recordings:.0f} s (by this call: 0 when they were made "
        f"before). An empty cache costs (the runs' own measured times, 1 rank each): "
        f"{cost['n_settles']} settles {cost['settles_s']:.0f} s + {prof['seeds']} baseline "
        f"drags {cost['baseline_drags_s']:.0f} s + {cost['n_fingerprint_drags']} fingerprint drags "
        f"{cost['fingerprint_drags_s']:.0f} s + at most {3 * HELDOUT} gate reruns ~{cost['refit_s']:.0f} s "
        f"= {cost['core_s'] / 60:.0f} core-min (what `intruder-diagnose prepare` makes once, but the "
        f"reruns); wall time per diagnosis here ({a.jobs} jobs): median "
        f"{np.median([r['wall_s'] for _, r in name_rows]):.0f} s."
    )
    # the channel sets as the rig's proof names them: the load cell alone, with the positions, with the spin too
    channels = (
        ("spin" if a.positions else "spin-without-positions")
        if a.spin
        else ("positions" if a.positions else "tension")
    )
    command = " ".join(
        ["benchmarks/bench_diagnose.py", "--profile", a.profile, "--out", str(a.out)]
        + (["--cache", str(a.cache)] if a.cache else [])
        + (["--prepared", str(a.prepared)] if a.prepared else [])
        + (["--positions"] if a.positions else [])
        + (["--spin"] if a.spin else [])
    )
    text, counts = table(
        name_rows,
        f"The own generator: blind proof of intruder-diagnose ({a.profile} profile, "
        f"{channels})",
        command,
        cost_words,
    )
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "proof.md").write_text(text)
    (a.out / "proof.json").write_text(json.dumps(rows_json, indent=1, default=str))
    summary = json.dumps(
        {
            "generator": "own",
            "channels": channels,
            "profile": a.profile,
            "recordings": len(name_rows),
            **counts,
        },
        indent=1,
    )
    (a.out / "summary.json").write_text(summary)
    if a.results:  # the table and its counts (benchmarks/diagnosis_results.py reads them)
        a.results.parent.mkdir(parents=True, exist_ok=True)
        a.results.write_text(text)
        a.results.with_suffix(".json").write_text(summary)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
