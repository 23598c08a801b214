#!/usr/bin/python3
"""Make a set of independent-rig recordings of the calibration drag (docs/rig.md).

    make_recordings.py --out DIR [--profile full|beyond|ci] [--nulls N] [--per-effect M] [--count C] [--jobs J]
                       [--effects E1,E2] [--strengths plain,subtle] [--plan-seed S]

Layout of DIR (the truth is kept apart from the recordings):

    DIR/tension/rig_NN.csv     time_s,tension_N                          (what a diagnosis gets)
    DIR/positions/rig_NN.csv   time_s,tension_N,tether_x_m,intruder_x_m  (the same drag, with encoders)
    DIR/spin/rig_NN.csv        ... and intruder_wy_rad_s                 (and a gyroscope in the intruder)
    DIR/setup.json             what a diagnosis may be told (box, --set values): no truth in it
    DIR/truth/manifest.json    per recording: effect, magnitude, nuisance values, seeds
    DIR/sim/rig_NN/            the rig's deck output (wire.csv, logs)

Resumable: a recording whose CSVs exist is skipped; a finished drag whose CSVs are missing
only goes through the measuring chain again. The plan (which recording hides what) is drawn
from `--plan-seed` and written once; a rerun reuses it.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import chain  # noqa: E402

LIGGGHTS = "/usr/bin/liggghts"
DECK = HERE / "rig.in"

# the rig's material and fixed geometry (Table 1, Section 2.1)
E, NU, RHO_NOMINAL, D_NOM = 1e8, 0.3, 2650.0, 0.025
MU_GW = math.tan(math.radians(16.6))

# rig seeds: primes above 900000 (the project's packings use the primes just above 10000,
# packing n -> the (2n)-th and (2n+1)-th; its own proof 100+: all below ~12000)
SEED_BASE = 900000

PROFILES = {
    # box length, stop, nulls, recordings per effect and strength, effects
    "full": {
        "box_x": 1.0,
        "x_stop": 0.9,
        "nulls": 20,
        "per_effect": 1,
        "effects": [
            "chain_compliance",
            "drag_ramp",
            "pulley_friction",
            "rolling_resistance",
            "wall_friction",
            "sensor_lowpass",
        ],
    },
    "ci": {
        "box_x": 0.6,
        "x_stop": 0.5,
        "nulls": 2,
        "per_effect": 1,
        "effects": ["chain_compliance", "sensor_lowpass"],
        "strengths": ["plain"],
    },
    # beyond one catalogue effect: an instrumented intruder unlike the grains (lighter, larger, of
    # another surface), two effects at once, and a bed the library has no effect for (a denser
    # pour), beside effect-free recordings
    "beyond": {
        "box_x": 1.0,
        "x_stop": 0.9,
        "nulls": 2,
        "per_effect": 1,
        "effects": [
            "intruder_density",
            "intruder_diameter",
            "intruder_friction",
            "chain_compliance+sensor_lowpass",
            "dense_pour",
        ],
    },
}

# magnitude ranges per strength: plain = clearly visible, subtle = near what a lab barely sees.
# The ranges: K/K_chain 0.5-2, ramp 0.05-0.3 s, pulley mu 0.1-0.3, rolling mu_r 0.1-0.3,
# wall mu 0.4-0.8, low-pass 5-50 Hz.
MAGNITUDES = {
    "chain_compliance": {"parameter": "K_over_K_chain", "plain": (1.5, 2.0), "subtle": (0.5, 0.6)},
    "drag_ramp": {"parameter": "ramp_time_s", "plain": (0.2, 0.3), "subtle": (0.05, 0.07)},
    "pulley_friction": {"parameter": "mu_pulley", "plain": (0.25, 0.3), "subtle": (0.1, 0.12)},
    "rolling_resistance": {"parameter": "mu_roll", "plain": (0.2, 0.3), "subtle": (0.1, 0.12)},
    "wall_friction": {"parameter": "mu_wall", "plain": (0.65, 0.8), "subtle": (0.4, 0.45)},
    "sensor_lowpass": {"parameter": "cutoff_hz", "plain": (5.0, 10.0), "subtle": (40.0, 50.0)},
    # the intruder's own properties (a smart grain: a shell with a sensor inside, of its own size
    # and surface), over the grains' density, the grains' 25 mm, and its friction with the grains
    "intruder_density": {
        "parameter": "rho_over_rho_grains",
        "plain": (0.3, 0.45),
        "subtle": (0.7, 0.8),
    },
    "intruder_diameter": {"parameter": "d_over_delta", "plain": (1.6, 2.0), "subtle": (1.2, 1.3)},
    "intruder_friction": {
        "parameter": "mu_intruder",
        "plain": (0.08, 0.12),
        "subtle": (0.55, 0.65),
    },
    # two at once: a softer chain and a slower load cell (the pair)
    "chain_compliance+sensor_lowpass": {
        "parameter": "",
        "parts": {"chain_compliance": (1.0, 1.5), "sensor_lowpass": (20.0, 30.0)},
    },
    # outside the library: the grains rained in four thin batches, a quarter second apart, thrown
    # down at 1 m/s (a denser, stronger bed; a thin slab each, so that a batch has left the hopper
    # before the next is poured into it)
    "dense_pour": {
        "parameter": "",
        "deck": {"pour_batches": 4, "pour_gap": 0.25, "pour_phi": 0.05, "pour_v": -1.0},
    },
}
ONE_STRENGTH = ("chain_compliance+sensor_lowpass", "dense_pour")  # made once, "plain"


def is_prime(n: int) -> bool:
    if n < 2 or n % 2 == 0:
        return n == 2
    return all(n % d for d in range(3, int(n**0.5) + 1, 2))


def primes_above(base: int, count: int) -> list[int]:
    out, n = [], base
    while len(out) < count:
        n += 1
        if is_prime(n):
            out.append(n)
    return out


def rayleigh_time(rho: float, r: float) -> float:
    g = E / (2 * (1 + NU))
    return math.pi * r * math.sqrt(rho / g) / (0.1631 * NU + 0.8766)


def draw_nuisance(rng: np.random.Generator) -> dict:
    """Per recording: differences from the model that no effect names."""
    rho = RHO_NOMINAL * (1 + rng.uniform(-0.05, 0.05))
    t_r = rayleigh_time(rho, 0.45 * D_NOM)  # smallest grain: 0.9 x 25 mm
    dt_frac = rng.uniform(0.10, 0.20)
    return {
        "weighting": str(rng.choice(["number", "volume"])),
        "dwell_s": float(rng.uniform(0.05, 0.4)),
        "rho": float(rho),
        "dt": float(dt_frac * t_r),
        "dt_over_rayleigh": float(dt_frac),
        "lead_in_s": float(rng.uniform(0.05, 0.3)),
        "zero_N": float(rng.uniform(-10.0, 10.0)),
        "phase_s": float(rng.uniform(0.0, 1e-3)),
    }


def make_plan(
    profile: str,
    nulls: int,
    per_effect: int,
    plan_seed: int,
    effects: list[str] | None = None,
    strengths: list[str] | None = None,
) -> dict:
    """The plan: which recording hides what, its nuisances and seeds. `effects`, `strengths`
    (default: the profile's) restrict it, e.g. to repeat one effect on fresh packings; the
    seeds are primes above SEED_BASE + 1000 (plan_seed mod 97), so another plan seed gives
    other packings."""
    cfg = PROFILES[profile]
    rng = np.random.default_rng(plan_seed)
    items = [
        {"effect": "none", "strength": "", "parameter": "", "value": None} for _ in range(nulls)
    ]
    for e in effects or cfg["effects"]:
        m = MAGNITUDES[e]
        for strength in (
            ["plain"]
            if e in ONE_STRENGTH
            else strengths or cfg.get("strengths", ["plain", "subtle"])
        ):
            for _ in range(per_effect):
                if "parts" in m:  # two effects at once, each at a magnitude of its own
                    items.append(
                        {
                            "effect": e,
                            "strength": strength,
                            "parameter": "",
                            "value": None,
                            "parts": {k: float(rng.uniform(*r)) for k, r in m["parts"].items()},
                        }
                    )
                elif "deck" in m:  # physics outside the library: no magnitude
                    items.append(
                        {"effect": e, "strength": strength, "parameter": "", "value": None}
                    )
                else:
                    lo, hi = m[strength]
                    items.append(
                        {
                            "effect": e,
                            "strength": strength,
                            "parameter": m["parameter"],
                            "value": float(rng.uniform(lo, hi)),
                        }
                    )
    order = rng.permutation(len(items))  # blind names: rig_NN in a random order
    seeds = primes_above(SEED_BASE + 1000 * (plan_seed % 97), 3 * len(items))
    recs = {}
    for k, i in enumerate(order):
        it = dict(items[i])
        it["nuisance"] = draw_nuisance(rng)
        it["seeds"] = {
            "fill1": seeds[3 * k],
            "fill2": seeds[3 * k + 1],
            "sizes": seeds[3 * k + 2],
            "noise": int(rng.integers(1, 2**31)),
        }
        recs[f"rig_{k:02d}"] = it
    return {
        "profile": profile,
        "plan_seed": plan_seed,
        "box_x": cfg["box_x"],
        "x_stop": cfg["x_stop"],
        "K_N_per_m": 20000.0,
        "V_m_per_s": 1.0,
        "rate_hz": 1000.0,
        "noise_N": 0.3,
        "pulley_wrap_rad": chain.WRAP,
        "recordings": recs,
    }


def deck_variables(plan: dict, it: dict) -> dict:
    n = it["nuisance"]
    v = {
        "seed_fill1": it["seeds"]["fill1"],
        "seed_fill2": it["seeds"]["fill2"],
        "seed_size": it["seeds"]["sizes"],
        "rho": n["rho"],
        "dt": n["dt"],
        "weighting": n["weighting"],
        "dwell": n["dwell_s"],
        "box_x": plan["box_x"],
        "x_stop": plan["x_stop"],
        "K": plan["K_N_per_m"],
        "V": plan["V_m_per_s"],
    }
    if it["effect"] in MAGNITUDES and "deck" in MAGNITUDES[it["effect"]]:
        v.update(MAGNITUDES[it["effect"]]["deck"])
    for e, x in parts(it).items():
        v.update(_effect_variables(e, x, n))
    return v


def parts(it: dict) -> dict:
    """{effect: value} of what a recording hides (one effect, the two of a pair, or none)."""
    if "parts" in it:
        return dict(it["parts"])
    return {} if it["value"] is None else {it["effect"]: it["value"]}


def _effect_variables(e: str, x: float, n: dict) -> dict:
    v = {}
    if e == "chain_compliance":
        v["kc_ratio"] = x
    elif e == "drag_ramp":
        v["ramp"] = x
    elif e == "rolling_resistance":
        v["mu_roll"] = x
    elif e == "wall_friction":
        v["mu_wall"] = x
    elif e == "intruder_density":
        v["rho_intr"] = x * n["rho"]
    elif e == "intruder_diameter":
        v["d_intr"] = x * D_NOM
    elif e == "intruder_friction":
        v["mu_intr"] = x
    return v


def chain_settings(plan: dict, it: dict) -> chain.ChainSettings:
    n = it["nuisance"]
    s = chain.ChainSettings(
        rate_hz=plan["rate_hz"],
        noise_N=plan["noise_N"],
        zero_N=n["zero_N"],
        lead_in_s=n["lead_in_s"],
        phase_s=n["phase_s"],
        seed=it["seeds"]["noise"],
    )
    hidden = parts(it)
    if "pulley_friction" in hidden:
        s.mu_pulley = hidden["pulley_friction"]
    if "sensor_lowpass" in hidden:
        s.cutoff_hz = hidden["sensor_lowpass"]
    return s


def run_deck(folder: Path, variables: dict, log) -> dict:
    folder = folder.resolve()
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / "done.txt"
    if not done.exists():
        # the deck is copied next to its output: what ran stays with what it made, and an edit
        # of rig.in never reaches a running drag (LIGGGHTS rereads its input at every jump)
        deck = folder / "rig.in"
        deck.write_text(DECK.read_text())
        args = [
            "/usr/bin/time",
            "-f",
            "%e %U %S",
            "-o",
            str(folder / "time.txt"),
            "nice",
            "-n",
            "10",
            LIGGGHTS,
            "-in",
            str(deck),
            "-log",
            str(folder / "log.lammps"),
            "-screen",
            str(folder / "screen.txt"),
            "-var",
            "out",
            str(folder),
        ]
        for k, val in variables.items():
            args += ["-var", k, str(val)]
        t0 = time.monotonic()
        with open(folder / "stdout.txt", "w") as so:
            rc = subprocess.run(
                args, stdout=so, stderr=subprocess.STDOUT, cwd=folder, start_new_session=True
            ).returncode
        wall = time.monotonic() - t0
        if rc != 0 or not done.exists():
            log_file = folder / "log.lammps"
            why = [
                ln
                for ln in (
                    log_file.read_text(errors="replace").splitlines() if log_file.exists() else []
                )
                if ln.startswith("rig.in: FAILED")
            ]
            raise RuntimeError(
                f"{folder}: LIGGGHTS exited with {rc}"
                + (f": {why[-1]}" if why else "")
                + f"; see {log_file}"
            )
        (folder / "wall_s.txt").write_text(f"{wall:.1f}\n")
        log(f"  {folder.name}: drag done in {wall:.0f} s")
    out = {}
    for name in ("fill.txt", "done.txt"):
        for line in (folder / name).read_text().splitlines():
            if "=" in line:
                k, val = (x.strip() for x in line.split("=", 1))
                try:
                    out[k] = float(val)
                except ValueError:
                    out[k] = val
    return out


def make_one(out: Path, name: str, plan: dict, log) -> dict:
    it = plan["recordings"][name]
    t_csv, p_csv, s_csv = (out / c / f"{name}.csv" for c in ("tension", "positions", "spin"))
    sim = out / "sim" / name
    if t_csv.exists() and p_csv.exists() and s_csv.exists() and (sim / "result.json").exists():
        return json.loads((sim / "result.json").read_text())
    res = run_deck(sim, deck_variables(plan, it), log)
    rec = chain.record(chain.read_wire(sim / "wire.csv"), chain_settings(plan, it))
    chain.write_csv(rec, s_csv, positions=True, spin=True)
    chain.write_csv(rec, p_csv, positions=True)
    chain.write_csv(rec, t_csv, positions=False)
    res["samples"] = len(rec["time_s"])
    timing = sim / "time.txt"
    if timing.exists():  # /usr/bin/time: wall, user, system seconds of the LIGGGHTS run
        wall, user, system = (float(x) for x in timing.read_text().split()[-3:])
        res["wall_s"], res["cpu_s"] = wall, user + system
    (sim / "result.json").write_text(json.dumps(res, indent=1))
    return res


def write_summary(out: Path, plan: dict) -> Path:
    """DIR/truth/summary.md: each recording's truth and what its deck measured (kept with the truth)."""
    lines = [
        "| recording | effect | value | weighting | rho | dt/T_R | dwell s | phi_core | intruder z m | "
        "surfaced at x m | stop | CPU s | wall s |",
        "|" + " --- |" * 13,
    ]
    cpu = []
    for name, it in plan["recordings"].items():
        f = out / "sim" / name / "result.json"
        r = json.loads(f.read_text()) if f.exists() else {}
        n = it["nuisance"]
        if r.get("cpu_s"):
            cpu.append(r["cpu_s"])
        val = "" if it["value"] is None else f"{it['value']:.3g}"
        sx = r.get("surfaced_at_x_m")
        lines.append(
            f"| {name} | {it['effect']} {it['strength']} | {val} | {n['weighting']} | {n['rho']:.0f} | "
            f"{n['dt_over_rayleigh']:.3f} | {n['dwell_s']:.2f} | {r.get('phi_core', float('nan')):.3f} | "
            f"{r.get('intruder_z_m', float('nan')):.4f} | "
            f"{'no' if sx is None or sx < 0 else f'{sx:.2f}'} | {r.get('stop', 'not made')} | "
            f"{r.get('cpu_s') or float('nan'):.0f} | {r.get('wall_s') or float('nan'):.0f} |"
        )
    head = [
        f"# Rig recordings {out}: truth and deck measurements",
        "",
        f"{len(cpu)} recordings made; CPU per recording: median {np.median(cpu) if cpu else float('nan'):.0f} s, "
        f"total {sum(cpu) / 60:.1f} min (LIGGGHTS, 1 rank, /usr/bin/time).",
        "",
    ]
    path = out / "truth" / "summary.md"
    path.write_text("\n".join(head + lines) + "\n")
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--profile", choices=sorted(PROFILES), default="full")
    p.add_argument("--nulls", type=int, help="effect-free recordings (default: the profile's)")
    p.add_argument("--per-effect", type=int, help="recordings per effect and strength (default 1)")
    p.add_argument("--jobs", type=int, default=1, help="LIGGGHTS processes at once (1 rank each)")
    p.add_argument("--plan-seed", type=int, default=20260)
    p.add_argument("--only", help="comma-separated recording names to make (default: all)")
    p.add_argument(
        "--count",
        type=int,
        help="make only the first COUNT recordings of the plan "
        "(e.g. 1 to time one before making the set)",
    )
    p.add_argument(
        "--effects",
        help=f"comma-separated effects of the plan (of {', '.join(MAGNITUDES)}; "
        "default: the profile's)",
    )
    p.add_argument(
        "--strengths", help="comma-separated strengths of the plan: plain, subtle (default: both)"
    )
    a = p.parse_args(argv)
    if a.jobs < 1:
        p.error(f"--jobs must be at least 1, got {a.jobs}")
    effects = a.effects.split(",") if a.effects else None
    strengths = a.strengths.split(",") if a.strengths else None
    for name, given, known in (
        ("--effects", effects, MAGNITUDES),
        ("--strengths", strengths, ("plain", "subtle")),
    ):
        bad = [x for x in given or [] if x not in known]
        if bad:
            p.error(f"{name}: unknown {', '.join(bad)} (known: {', '.join(known)})")
    cfg = PROFILES[a.profile]
    nulls = cfg["nulls"] if a.nulls is None else a.nulls
    per = cfg["per_effect"] if a.per_effect is None else a.per_effect
    if nulls < 0 or per < 0:
        p.error("--nulls and --per-effect must be >= 0")
    a.out.mkdir(parents=True, exist_ok=True)
    manifest = a.out / "truth" / "manifest.json"
    plan = make_plan(a.profile, nulls, per, a.plan_seed, effects, strengths)
    if manifest.exists():
        old = json.loads(manifest.read_text())
        if old["recordings"].keys() != plan["recordings"].keys() or old["plan_seed"] != a.plan_seed:
            p.error(
                f"{manifest} holds another plan (seed {old['plan_seed']}, "
                f"{len(old['recordings'])} recordings); use another --out"
            )
        plan = old
    else:
        manifest.parent.mkdir(parents=True, exist_ok=True)
        manifest.write_text(json.dumps(plan, indent=1))
    setup = {
        "setup": "calibration",
        "diagnose_set": ["wire_guide=0"]
        + (
            [f"box_x={plan['box_x']}", f"x_stop_m={plan['x_stop']}"] if plan["box_x"] != 1.0 else []
        ),
        "rate_hz": plan["rate_hz"],
        "noise_N": plan["noise_N"],
        "K_N_per_m": plan["K_N_per_m"],
        "V_m_per_s": plan["V_m_per_s"],
    }
    (a.out / "setup.json").write_text(json.dumps(setup, indent=1))
    names = list(plan["recordings"])
    if a.only:
        unknown = [n for n in a.only.split(",") if n not in plan["recordings"]]
        if unknown:
            p.error(f"--only: unknown recording(s) {', '.join(unknown)}")
        names = a.only.split(",")
    if a.count is not None:
        if a.count < 1:
            p.error(f"--count must be at least 1, got {a.count}")
        names = names[: a.count]
    print(
        f"make_recordings: {len(names)} recordings into {a.out} ({a.profile}, {a.jobs} at a time)",
        flush=True,
    )
    t0 = time.monotonic()
    failed = []

    def one(name):
        try:
            r = make_one(a.out, name, plan, lambda m: print(m, flush=True))
            print(
                f"{name}: {r.get('stop')} at x = {r.get('intruder_x_end_m', float('nan')):.3f} m, "
                f"{r['samples']} samples, CPU {r.get('cpu_s') or float('nan'):.0f} s",
                flush=True,
            )
        except Exception as e:  # one failed drag must not stop the set
            failed.append(name)
            print(f"{name}: FAILED: {e}", flush=True)

    with ThreadPoolExecutor(a.jobs) as pool:
        list(pool.map(one, names))
    print(
        f"make_recordings: done in {time.monotonic() - t0:.0f} s; {len(failed)} failed "
        f"{' '.join(failed)}; summary {write_summary(a.out, plan)}",
        flush=True,
    )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
