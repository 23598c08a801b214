#!/usr/bin/env python3
"""Cost of compute force/chains on settled beds of ~7 500, 15 000 and 30 000 grains.

The issue's targets: <= 50 ms per call at 30 000 grains, and <= 5 % loop-time
overhead when the chains are evaluated every 100 steps.

What it does:
  1. Settles (or reuses) one packing per size with inputs/settle.in
     -var setup parametric (10 mm grains +-10 %, periodic in x and y, the
     intruder created first at z = 0.1 m and held out of the integrator
     while the bed settles), run through intruder.stage.run_stage() into
     benchmarks/out/chains_bed_NXxNY/. The sizes keep the cover (0.2 m of
     grains above the intruder: a 0.3 m deep bed) and change the footprint:
     15 x 15, 21 x 21 and 30 x 30 diameters give ~7 600, ~14 900 and
     ~30 500 grains. Seeds 10007 / 10009 (packing 0).
  2. From each packing runs N steps (default 1000) of a drag (fix
     virtual/spring K = 1000 N/m, V = 0.5 m/s, in every variant) in four
     variants, deck in.bench_chains:
       none      no force/chains compute;
       store     the compute defined with every 100, never invoked: its
                 internal fix still collects the contacts every 100 steps
                 (contacts recompute: a dry run of the pair evaluation),
                 so this is that collection without the walk;
       chains    invoked every 100 steps (fix ave/time 100 1 100 c_ch[1] ...);
       chains10  invoked every 10 steps (10x the calls).
     Interleaved and rotated, single rank, one at a time, a warm-up round
     first (benchmarks/_harness.py).
  3. Per-call time = (loop(chainsX) - loop(store)) / calls, from the medians,
     and the same from LIGGGHTS' 'Other' time (where the compute's cost is
     booked, via fix ave/time's end_of_step; it excludes the pair-time noise).
     Overhead at every 100 steps = chains / none. Contacts: compute
     contact/atom summed / 2 at the end of the run.

Example:
  .venv/bin/python benchmarks/bench_force_chains.py   # --exe DRIVER for another build
"""

import argparse
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import _harness as h
from intruder.stage import run_stage

DECK = h.HERE / "in.bench_chains"
VARIANTS = ("none", "store", "chains", "chains10")
EVERY = {"chains": 100, "chains10": 10}
SIZES = ((15, 15), (21, 21), (30, 30))
COVER = 0.2
SEEDS = {"seed": 10007, "seed_sizes": 10009}
TARGET_MS = 50.0
TARGET_OVERHEAD = 1.05


def calls_in(path):
    """Invocations of the compute = data lines fix ave/time wrote."""
    with open(path) as f:
        return sum(1 for line in f if line.strip() and not line.startswith("#"))


TILE_BASE = {
    "setup": "parametric",
    "n_cells_x": 10,
    "n_cells_y": 10,
    "y_start": 5,
    "seed": 10007,
    "seed_sizes": 10009,
}
SUMMARY = re.compile(
    r"compute force/chains \S+: (\d+) evaluations on (\d+) rank\(s\); rank 0: local pass "
    r"([0-9.eE+-]+) s, reduction and rounds ([0-9.eE+-]+) s, walk ([0-9.eE+-]+) s "
    r"\(([0-9.eE+-]+) ms per evaluation\); last: ([0-9.eE+-]+) rounds, ([0-9.eE+-]+) contacts walked"
)
ROUNDS_MEAN = re.compile(r"; ([0-9.eE+-]+) rounds per evaluation \(mean\)")
TAP = re.compile(
    r"fix contact/tap \S+: (\d+) dry runs of the pair evaluation on \d+ rank\(s\); "
    r"rank 0: ([0-9.eE+-]+) s"
)
OFF_EVERY = 10**7  # chains "off": the compute evaluates at step 0 only


def tiled_beds(args):
    """The 10 x 10 packing (settled or reused) and its 2 x 2 and 4 x 4 tilings."""
    base = Path(args.outdir) / "chains_tile_10x10"
    meta_file = base / "meta.json"
    ok = meta_file.exists() and json.loads(meta_file.read_text()).get("status") == "ok"
    if not ok:
        print(f"# settling the 10 x 10 bed on {args.settle_ranks} rank(s) ...", flush=True)
        meta = run_stage(
            "settle",
            base,
            TILE_BASE,
            ranks=args.settle_ranks,
            driver=Path(args.exe),
            inputs=Path(args.inputs),
        )
        if meta["status"] != "ok":
            sys.exit(f"settling {base} failed: {meta.get('error')}")
    meta = json.loads(meta_file.read_text())
    beds = {}
    for t in args.tiles:
        if t == 1:
            beds[t] = base / "packing.restart"
            continue
        out = Path(args.outdir) / f"chains_tile_{10 * t}x{10 * t}.restart"
        if not out.exists():
            cmd = [
                args.exe,
                "-in",
                str(h.HERE / "in.bench_tile"),
                "-var",
                "inputs",
                args.inputs,
                "-var",
                "packing",
                str(base / "packing.restart"),
                "-var",
                "tiles",
                str(t),
                "-var",
                "out",
                str(out),
                "-log",
                str(out) + ".log",
                "-screen",
                str(out) + ".screen",
            ]
            r = subprocess.run(cmd, cwd=args.outdir, capture_output=True, text=True)
            if r.returncode != 0 or not out.exists():
                sys.exit(f"tiling failed: {out}.screen")
        beds[t] = out
    return meta, beds


def drag_run(args, bed, tiles, ranks, on, name, contacts="recompute", x_stop_d=None):
    out = Path(args.outdir) / name
    variables = {
        "setup": "parametric",
        "packing": str(bed),
        "K": 1000,
        "V": args.rate,
        "x_stop_d": args.x_stop_d if x_stop_d is None else x_stop_d,
        "n_cells_x": 10 * tiles,
        "n_cells_y": 10 * tiles,
        "chains_every": 1 if on else OFF_EVERY,
        "chain_contacts": contacts,
    }
    if args.max_wait > 0:
        h.wait_for_quiet(args.max_wait)
    load0 = os.getloadavg()[0]
    own0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    meta = run_stage(
        "drag", out, variables, ranks=ranks, driver=Path(args.exe), inputs=Path(args.inputs)
    )
    wall = time.monotonic() - t0
    own1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (own1.ru_utime - own0.ru_utime) + (own1.ru_stime - own0.ru_stime)
    if meta["status"] != "ok":
        sys.exit(f"{name} failed: {meta.get('error')}")
    res = read_run(out, on)
    res.update(wall=wall, cpu=cpu, load=(load0 + os.getloadavg()[0]) / 2)
    return res


def read_run(out, on=True):
    """What the model needs from a finished run's folder (its log): loop time, steps, atoms,
    the compute's and the contact tap's summaries. (Wall, CPU time and load are measured by
    the harness around the run, not stored: NaN for a run read back with --reuse-runs.)"""
    out = Path(out)
    text = (out / "log.liggghts").read_text(errors="replace")
    loops = [float(x) for x in re.findall(r"^Loop time of ([-+0-9.eE]+)", text, re.M)]
    steps = [
        int(x) for x in re.findall(r"^Loop time of \S+ on \d+ procs for (\d+) steps", text, re.M)
    ]
    atoms = int(re.findall(r"with (\d+) atoms", text)[-1])
    m = SUMMARY.search(text)
    comm = sum(float(x) for x in re.findall(r"^Comm\s+time \(%\) = ([-+0-9.eE]+)", text, re.M))
    nan = float("nan")
    res = {
        "wall": nan,
        "cpu": nan,
        "load": nan,
        "loop": sum(loops),
        "steps": sum(steps),
        "atoms": atoms,
        "comm_share": comm / max(sum(loops), 1e-12),
    }
    if m:
        res.update(
            evals=int(m.group(1)),
            local=float(m.group(3)),
            rounds_s=float(m.group(4)),
            walk=float(m.group(5)),
            rounds=float(m.group(7)),
            walked=float(m.group(8)),
        )
        mm = ROUNDS_MEAN.search(text)
        if mm:
            res["rounds_mean"] = float(mm.group(1))
    tap = TAP.search(text)
    if tap and on:
        res.update(dry_runs=int(tap.group(1)), dry_s=float(tap.group(2)))
    return res


def rounds_at(rows, tiles):
    """Mean rounds per evaluation measured at each rank count on one bed: the rounds-only
    runs (--rounds-ranks) where there are any, else the pairs' runs; {} when not recorded.
    The rounds (one collective each) depend on how the ranks cut the bed, so the model
    takes them at P ranks, not at 1."""
    out = {}
    for r in rows:
        if r["tiles"] == tiles and r.get("rounds_mean") is not None:
            if r.get("rounds_only") or r["ranks"] not in out:
                out[r["ranks"]] = r["rounds_mean"]
    return {int(k): v for k, v in out.items()}


def cost_model(rows, args):
    """Chain share at 1, 2, 16 and 64 ranks from the 1-rank measurements.

    Per evaluation, from the timers of the compute and of its contact tap (rank
    0, wall): the local pass (a pass over the rank's contacts) plus the tap's
    dry run of the pair evaluation (contacts recompute), both shrinking as 1/P
    like the step (where the dry run was not timed, the store of contacts
    store: the local pass times --store-factor, from the CPU profile); the
    walk (the same on every rank, tens of contacts: it does not shrink); the
    collectives (one MPI_Allreduce, then one MPI_Allgather per round) at
    latency x log2(P) each. The step scales as 1/P (optimistic
    for the step; a step that scales worse makes the share smaller). Timers and
    step are wall times under the same load, so their ratio is what counts.
    The loop-time difference on - off is printed beside it (noisy under load)."""
    print()
    print("cost model: share = extra / (steps per evaluation x step + extra), per evaluation")
    print(
        "  extra(P) = (local pass + dry run) / P + walk + (1 + rounds(P)) x latency x log2(P), "
        "rounds(P) measured at P ranks where run (else see '*')"
    )
    print(
        f"  step(P) = step at 1 rank / P; latency {args.latency_us} us per collective per log2(P) "
        "(a shared-memory MPI figure: stated, not measured here)"
    )
    hdr = (
        f"{'grains':>7s} {'ms/step':>8s} {'local ms':>8s} {'dry ms':>7s} {'walk ms':>7s} {'rounds':>6s} "
        f"{'on-off ms':>9s} {'share@1':>8s} {'share@2':>8s} {'share@16':>8s} {'share@64':>8s}"
    )
    print(hdr)
    print("-" * len(hdr))
    model = []
    for t in args.tiles:
        timed = [r for r in rows if not r.get("rounds_only")]
        r1 = next((r for r in timed if r["tiles"] == t and r["ranks"] == 1), None)
        if r1 is None:
            continue  # no 1-rank runs of this bed: no model
        r2 = next((r for r in timed if r["tiles"] == t and r["ranks"] == 2), None)
        interval = r1["steps"] / max(1, r1["evals"])
        dry_ms = r1.get("dry_ms")
        scaling_ms = r1["local_ms"] + (
            dry_ms if dry_ms is not None else args.store_factor * r1["local_ms"]
        )
        shares = {}
        at = rounds_at(rows, t)
        assumed = []
        for P in (1, 2, 16, 64):
            # rounds not measured at P: the largest measured at fewer ranks, a lower bound (the
            # rounds grow with the subdomains a path crosses); flagged with '*'
            fewer = [v for q, v in at.items() if q <= P]
            R = at[P] if P in at else (max(fewer) if fewer else r1["rounds"])
            if P not in at:
                assumed.append(P)
            comm = (1 + R) * args.latency_us * 1e-3 * math.log2(P)
            extra = scaling_ms / P + r1["walk_ms"] + comm
            shares[P] = extra / (interval * r1["ms_step"] / P + extra)
        meas2 = (r2["loop_on"] - r2["loop_off"]) / r2["loop_on"] if r2 else float("nan")
        model.append(
            {
                "atoms": r1["atoms"],
                "interval": interval,
                "measured_share2": meas2,
                "dry_ms": dry_ms,
                "rounds_at": at,
                "rounds_assumed_at": assumed,
                **{f"share{P}": v for P, v in shares.items()},
            }
        )
        print(
            f"{r1['atoms']:7d} {r1['ms_step']:8.2f} {r1['local_ms']:8.2f} "
            f"{dry_ms if dry_ms is not None else float('nan'):7.2f} {r1['walk_ms']:7.3f} "
            f"{r1['rounds']:6.0f} {r1['ms_extra']:9.2f} "
            + " ".join(
                f"{100 * shares[P]:7.1f}%{'*' if P in assumed else ''}" for P in (1, 2, 16, 64)
            )
            + (f"   (measured at 2 ranks: {100 * meas2:.1f} %)" if r2 else "")
        )
        if at:
            print(
                "        rounds per evaluation measured at P ranks: "
                + ", ".join(f"{P}: {v:.2f}" for P, v in sorted(at.items()))
            )
        if assumed:
            print(
                f"        * rounds not measured at {assumed} ranks: the largest measured at fewer "
                "ranks used (a lower bound; --rounds-ranks measures them)"
            )
    if model:
        print(f"  ({model[-1]['interval']:.1f} steps per evaluation: sample_dt / dt)")
    return model


def rounds_runs(args, beds):
    """The rounds at more ranks than the machine has cores (oversubscribed: the times of these
    runs mean nothing, the rounds are a property of the decomposition and the contacts): one
    short drag with chains every sample per bed and rank count of --rounds-ranks."""
    rows = []
    if not args.rounds_ranks:
        return rows
    print()
    print(
        f"rounds per evaluation at more ranks (chains every sample, drag to x = "
        f"{args.rounds_x_stop_d} diameters, oversubscribed; rounds only; driver {args.exe}):"
    )
    for t in args.tiles:
        for P in args.rounds_ranks:
            name = f"rounds_t{t}_np{P}"
            res = (
                read_run(Path(args.outdir) / name)
                if args.reuse_runs
                else drag_run(args, beds[t], t, P, True, name, x_stop_d=args.rounds_x_stop_d)
            )
            rows.append(
                {
                    "tiles": t,
                    "ranks": P,
                    "atoms": res["atoms"],
                    "rounds_only": True,
                    "evals": res.get("evals"),
                    "rounds_mean": res.get("rounds_mean"),
                    "walked": res.get("walked"),
                }
            )
            print(
                f"  {res['atoms']:7d} grains, {P:3d} ranks: {res.get('evals')} evaluations, "
                f"{res.get('rounds_mean', float('nan')):.2f} rounds per evaluation (mean), "
                f"last walked {res.get('walked', float('nan')):.0f} contacts, wall {res['wall']:.0f} s",
                flush=True,
            )
    return rows


def scaling(args):
    if args.reuse_json:
        saved = json.loads(Path(args.reuse_json).read_text())
        rows = saved["rows"]
        args.tiles = sorted({r["tiles"] for r in rows})
        cost_model(rows, args)
        return 0
    meta, beds = tiled_beds(args)
    if args.rounds_only:
        rows = rounds_runs(args, beds)
        with open(os.path.join(args.outdir, "bench_force_chains_rounds.json"), "w") as f:
            json.dump({"exe": str(args.exe), "rows": rows}, f, indent=1)
        return 0
    print(
        f"# 10 x 10 bed: {meta.get('grain_count')} grains, settled in "
        f"{meta['wall_time_s']:.0f} s on {meta['ranks']} rank(s); tiles {args.tiles}"
    )
    results = {}  # (tiles, ranks, on) -> [res]
    for t in args.tiles:
        repeats = args.repeats if t == args.target_tiles else args.model_repeats
        for r in range(repeats):
            order = args.ranks if r % 2 == 0 else args.ranks[::-1]
            for ranks in order:
                variants = [True, False] + (["store"] if args.with_store else [])
                shift = (r + ranks) % len(variants)  # rotated: each variant in each place
                for on in variants[shift:] + variants[:shift]:
                    label = "store" if on == "store" else ("on" if on else "off")
                    name = f"scale_t{t}_np{ranks}_{label}_r{r}"
                    res = (
                        read_run(Path(args.outdir) / name, bool(on))
                        if args.reuse_runs
                        else drag_run(
                            args,
                            beds[t],
                            t,
                            ranks,
                            bool(on),
                            name,
                            "store" if on == "store" else "recompute",
                        )
                    )
                    results.setdefault((t, ranks, on), []).append(res)
                    print(
                        f"#   {name}: {res['atoms']} grains, {res['steps']} steps, loop "
                        f"{res['loop']:.2f} s, wall {res['wall']:.2f} s, load {res['load']:.1f}"
                        + (
                            f", chains: {res['evals']} evals, local {res['local']:.3f} s, "
                            f"rounds {res['rounds_s']:.3f} s, walk {res['walk']:.3f} s"
                            if on and "evals" in res
                            else ""
                        ),
                        flush=True,
                    )
    med = statistics.median
    print()
    print(
        f"drag.in defaults (K = 1000 N/m, V = {args.rate} m/s, sample_dt 0.5 ms) from x = 2 to "
        f"{args.x_stop_d} diameters; chains every sample (on) vs chains_every {OFF_EVERY} (off); "
        f"medians over repeats; load = 1-min load average during the run (2 cores)"
    )
    hdr = (
        f"{'grains':>7s} {'ranks':>5s} {'steps':>5s} {'loop on':>8s} {'loop off':>8s} "
        f"{'paired':>7s} {'wall on':>8s} {'wall off':>8s} {'ms/step':>8s} {'evals':>5s} "
        f"{'local':>7s} {'rounds':>7s} {'walk':>7s} {'ms/eval':>8s} {'rnds':>5s} "
        f"{'walked':>6s} {'load':>5s}"
    )
    print(hdr)
    print("-" * len(hdr))
    rows = []
    for t in args.tiles:
        for ranks in args.ranks:
            on, off = results[(t, ranks, True)], results[(t, ranks, False)]
            ev = on[0].get("evals", 1)
            row = {
                "tiles": t,
                "ranks": ranks,
                "atoms": on[0]["atoms"],
                "steps": on[0]["steps"],
                "loop_on": med(x["loop"] for x in on),
                "loop_off": med(x["loop"] for x in off),
                "paired": med(a["loop"] / b["loop"] for a, b in zip(on, off)),
                "wall_on": med(x["wall"] for x in on),
                "wall_off": med(x["wall"] for x in off),
                "cpu_on": med(x["cpu"] for x in on),
                "cpu_off": med(x["cpu"] for x in off),
                "cpu_paired": med(a["cpu"] / b["cpu"] for a, b in zip(on, off)),
                "evals": ev,
                "local_ms": 1e3 * med(x["local"] for x in on) / ev,
                "rounds_ms": 1e3 * med(x["rounds_s"] for x in on) / ev,
                "walk_ms": 1e3 * med(x["walk"] for x in on) / ev,
                "rounds": med(x["rounds"] for x in on),
                "walked": med(x["walked"] for x in on),
                "rounds_mean": (
                    med(x["rounds_mean"] for x in on)
                    if all("rounds_mean" in x for x in on)
                    else None
                ),
                # the contact tap's dry run of the pair evaluation (contacts recompute)
                "dry_ms": (
                    1e3 * med(x["dry_s"] for x in on) / ev
                    if all("dry_s" in x for x in on)
                    else None
                ),
                "load": med(x["load"] for x in on + off),
            }
            # the chains' own share of the "on" loop, from rank 0's timers in the same run (the
            # tap's dry runs + the compute's local pass, rounds and walk): a ratio within one
            # run, which a machine whose speed drifts between runs leaves alone
            if all("dry_s" in x for x in on):
                row["own_share"] = med(
                    (x["dry_s"] + x["local"] + x["rounds_s"] + x["walk"]) / x["loop"] for x in on
                )
            row["ms_step"] = 1e3 * row["loop_off"] / row["steps"]
            row["ms_eval"] = row["local_ms"] + row["rounds_ms"] + row["walk_ms"]
            # the whole extra cost per evaluation, from the loop times (includes the
            # pair style's per-contact store on the evaluated step)
            row["ms_extra"] = 1e3 * (row["loop_on"] - row["loop_off"]) / ev
            rows.append(row)
            print(
                f"{row['atoms']:7d} {ranks:5d} {row['steps']:5d} {row['loop_on']:8.2f} "
                f"{row['loop_off']:8.2f} {row['paired']:7.3f} {row['wall_on']:8.2f} "
                f"{row['wall_off']:8.2f} {row['ms_step']:8.2f} {ev:5d} {row['local_ms']:7.2f} "
                f"{row['rounds_ms']:7.2f} {row['walk_ms']:7.2f} {row['ms_eval']:8.2f} "
                f"{row['rounds']:5.0f} {row['walked']:6.0f} {row['load']:5.1f}"
            )
    if args.with_store:
        print()
        print(
            "the same drag with chains every sample through LIGGGHTS' per-contact store "
            "(contacts store), run beside the two above:"
        )
        for row in rows:
            st = results[(row["tiles"], row["ranks"], "store")]
            on = results[(row["tiles"], row["ranks"], True)]
            off = results[(row["tiles"], row["ranks"], False)]
            row["loop_store"] = med(x["loop"] for x in st)
            row["store_paired"] = med(a["loop"] / b["loop"] for a, b in zip(st, off))
            row["on_store_paired"] = med(a["loop"] / b["loop"] for a, b in zip(on, st))
            cs = {
                k: med(x["comm_share"] for x in v)
                for k, v in (("off", off), ("on", on), ("store", st))
            }
            print(
                f"  {row['atoms']:7d} grains, {row['ranks']} rank(s): loop store {row['loop_store']:.2f} s, "
                f"store/off {row['loop_store'] / row['loop_off']:.3f} (medians), "
                f"{row['store_paired']:.3f} (paired); recompute/store {row['on_store_paired']:.3f} (paired); "
                f"LIGGGHTS' Comm share of the loop (in-run): off {100 * cs['off']:.1f} %, "
                f"recompute {100 * cs['on']:.1f} %, store {100 * cs['store']:.1f} %"
            )
    print()
    tgt = [r for r in rows if r["tiles"] == args.target_tiles]
    print(
        "CPU time of the runs (user + system of the whole mpirun, start-up included; less "
        "sensitive to other load than wall time, but MPI's busy waiting counts at 2 ranks):"
    )
    for r in rows:
        print(
            f"  {r['atoms']:7d} grains, {r['ranks']} rank(s): on {r['cpu_on']:.2f} s, off "
            f"{r['cpu_off']:.2f} s, on/off {r['cpu_on'] / r['cpu_off']:.3f} (medians), "
            f"{r['cpu_paired']:.3f} (paired)"
        )
    print()
    for r in rows:
        if "own_share" in r:
            f = r["own_share"]
            print(
                f"  in-run share of the chains, {r['atoms']} grains, {r['ranks']} rank(s): {100 * f:.1f} % "
                f"of the loop (dry run {r['dry_ms']:.2f} ms + compute {r['ms_eval']:.2f} ms per "
                f"evaluation, rank 0): overhead {100 * f / (1 - f):+.1f} % over the same run without them"
            )
    for r in tgt:
        own = (
            f"; in-run timers {100 * r['own_share'] / (1 - r['own_share']):+.1f} %"
            if "own_share" in r
            else ""
        )
        print(
            f"target: chains every sample <= 10 % over chains off, {r['ranks']} rank(s), "
            f"{r['atoms']} grains: {100 * (r['loop_on'] / r['loop_off'] - 1):+.1f} % (medians), "
            f"{100 * (r['paired'] - 1):+.1f} % (paired){own}: "
            f"{'MET' if r['loop_on'] / r['loop_off'] <= 1.10 else 'NOT MET'} (by the medians)"
        )
    one = {r["ranks"]: r for r in tgt}
    if 1 in one and 2 in one:
        sp_on = one[1]["loop_on"] / one[2]["loop_on"]
        sp_off = one[1]["loop_off"] / one[2]["loop_off"]
        spw = one[1]["wall_on"] / one[2]["wall_on"]
        print(
            f"target: 2-rank speedup of the default drag >= 1.6: {sp_on:.2f} from the loop "
            f"times, {spw:.2f} from the wall times (chains off: {sp_off:.2f}): "
            f"{'MET' if sp_on >= 1.6 else 'NOT MET'}"
        )
    rows += rounds_runs(args, beds)
    model = cost_model(rows, args)
    with open(os.path.join(args.outdir, "bench_force_chains_scaling.json"), "w") as f:
        json.dump(
            {
                "rows": rows,
                "model": model,
                "runs": {f"{k[0]}_{k[1]}_{k[2]}": v for k, v in results.items()},
            },
            f,
            indent=1,
        )
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    h.add_common_arguments(p, inputs=True)
    h.add_round_arguments(p, steps=1000, repeats=4)
    p.add_argument(
        "--settle-ranks", type=int, default=1, help="MPI ranks for settling the beds (default 1)"
    )
    p.add_argument(
        "--sizes",
        default=",".join(f"{a}x{b}" for a, b in SIZES),
        help="footprints in diameters (default 15x15,21x21,30x30)",
    )
    p.add_argument(
        "--mode",
        choices=("calls", "scaling"),
        default="calls",
        help="calls: per-call cost on the bench_chains deck (below); scaling: the "
        "default drag deck with chains on/off on tiled beds, 1 and 2 ranks, "
        "timings per part and the cost model",
    )
    p.add_argument(
        "--tiles",
        default="1,2,4",
        help="scaling: tilings of the 10 x 10 bed (1: 6 887, 2: 27 548, 4: 110 192 grains)",
    )
    p.add_argument(
        "--target-tiles",
        type=int,
        default=2,
        help="scaling: the tiling standing for the parametric bed (20 x 20 diameters)",
    )
    p.add_argument(
        "--model-repeats",
        type=int,
        default=1,
        help="scaling: repeats on the other beds (cost model only)",
    )
    p.add_argument("--rate", type=float, default=4.0, help="scaling: drag rate V [m/s]")
    p.add_argument(
        "--with-store",
        action="store_true",
        help="scaling: also run the drag with chains every sample through LIGGGHTS' "
        "per-contact store (contacts store), interleaved with the others",
    )
    p.add_argument("--ranks", default="1,2", help="scaling: rank counts (default 1,2)")
    p.add_argument(
        "--store-factor",
        type=float,
        default=0.3,
        help="scaling: the pair style's store per evaluation relative to the local pass "
        "(CPU profile, 27 545 grains: add_partner 0.55 %% of the samples against "
        "0.55 + 1.53 %% in closest_image and the compute; has_partner, inlined in "
        "the pair loop, is not separable)",
    )
    p.add_argument(
        "--reuse-json",
        default="",
        help="scaling: print the cost model again from a saved bench_force_chains_scaling.json",
    )
    p.add_argument(
        "--x-stop-d",
        type=float,
        default=8.0,
        help="scaling: stop the drag at this x [diameters] (the deck's default 18)",
    )
    p.add_argument(
        "--rounds-ranks",
        default="",
        help="scaling: rank counts (e.g. 4,16,64) at which one short run per bed measures "
        "the rounds per evaluation for the cost model (oversubscribed; default none)",
    )
    p.add_argument(
        "--reuse-runs",
        action="store_true",
        help="scaling: read the runs of these options back from --outdir's run folders "
        "instead of running them (loop times and summaries; wall and CPU not stored)",
    )
    p.add_argument(
        "--rounds-only",
        action="store_true",
        help="scaling: only the rounds-only runs of --rounds-ranks (no timed pairs, no model)",
    )
    p.add_argument(
        "--rounds-x-stop-d",
        type=float,
        default=3.0,
        help="scaling: where the rounds-only runs stop, in diameters (default 3)",
    )
    p.add_argument(
        "--latency-us",
        type=float,
        default=3.0,
        help="scaling: cost model's MPI latency per collective per log2(ranks) [us]",
    )
    args = p.parse_args()
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    if args.mode == "scaling":
        h.resolve(args, "compute force/chains scaling benchmark (default drag deck)")
        args.tiles = [int(t) for t in args.tiles.split(",")]
        args.ranks = [int(r) for r in args.ranks.split(",")]
        try:
            args.rounds_ranks = [int(r) for r in args.rounds_ranks.split(",") if r.strip()]
        except ValueError:
            p.error(
                f"--rounds-ranks must be a comma-separated list of integers, got {args.rounds_ranks!r}"
            )
        if any(r < 1 for r in args.rounds_ranks):
            p.error(f"--rounds-ranks must be >= 1, got {args.rounds_ranks}")
        rc = scaling(args)
        print(f"# load avg {h.loadavg()} (at end)")
        return rc
    h.resolve(args, "compute force/chains cost benchmark")

    beds = []
    for nx, ny in sizes:
        folder = Path(args.outdir) / f"chains_bed_{nx}x{ny}"
        variables = {
            "setup": "parametric",
            "n_cells_x": nx,
            "n_cells_y": ny,
            "cover": COVER,
            **SEEDS,
        }
        meta = h.settled(
            folder,
            variables,
            f"the {nx} x {ny} bed",
            args.settle_ranks,
            args.exe,
            args.max_wait,
            args.inputs,
        )
        s = meta["summary"]
        how = "reused" if meta["reused"] else "settled now"
        print(
            f"# bed {nx}x{ny}: {meta.get('grain_count')} grains, cover {COVER} m, "
            f"settle {s.get('settle_time_s')} s simulated, "
            f"{meta['wall_time_s']:.0f} s wall on {meta['ranks']} rank(s) ({how}), "
            f"phi {s.get('solid_fraction_window', float('nan')):.3f}, "
            f"sigma_zz {s.get('vertical_stress_at_intruder_Pa', float('nan')):.0f} Pa",
            flush=True,
        )
        beds.append((nx, ny, folder, meta))

    table = []
    for nx, ny, folder, meta in beds:
        common = {
            "inputs": args.inputs,
            "packing": str(folder / "packing.restart"),
            "n_cells_x": nx,
            "n_cells_y": ny,
            "cover": COVER,
            "nsteps": args.steps,
        }

        def run(v, tag):
            name = f"chains_{nx}x{ny}_{v}_{tag}"
            cfile = os.path.join(args.outdir, name + ".chains")
            if os.path.exists(cfile):
                os.remove(cfile)
            text, _, others = h.run_liggghts(
                args.exe, DECK, name, args.outdir, dict(common, variant=v, chainsfile=cfile)
            )
            # the timed run is the first 'Loop time' block; the second is
            # the 'run 0' that counts the contacts
            first = text.index("Loop time of")
            second = text.find("Loop time of", first + 1)
            timed_text = text[:second] if second > 0 else text
            res = {
                **h.loop_breakdown(timed_text, ("Pair", "Other")),
                "atoms": h.grab(r"^CHAINS .* atoms (\d+)", text, "atoms", int),
                "contacts": h.grab(r"^CHAINS .* contacts " + h.NUM, text, "contacts"),
                "calls": calls_in(cfile) if v in EVERY else 0,
                "others": others,
            }
            if v in EVERY:
                last = open(cfile).read().split("\n")
                last = [x for x in last if x.strip() and not x.startswith("#")][-1].split()
                res["chains"], res["strong"], res["walks"] = (
                    float(last[1]),
                    float(last[2]),
                    float(last[3]),
                )
            return res

        results = h.interleaved(
            VARIANTS, args.warmup, args.repeats, args.max_wait, run, label=f"{nx}x{ny} "
        )

        def med(v, key="loop"):
            return h.median(results, v, key)

        row = {
            "size": f"{nx}x{ny}",
            "atoms": results["none"][0]["atoms"],
            "contacts": med("none", "contacts"),
            "contacts_per_grain": med("none", "contacts") / results["none"][0]["atoms"],
            "settle_wall": meta["wall_time_s"],
            "settle_ranks": meta["ranks"],
            "settle_sim": meta["summary"].get("settle_time_s"),
            "busiest": h.busiest(results),
        }
        for v in VARIANTS:
            row[f"loop_{v}"] = med(v)
            row[f"other_{v}"] = med(v, "other")
            row[f"builds_{v}"] = med(v, "builds")
        for v in EVERY:
            calls = results[v][0]["calls"]
            row[f"calls_{v}"] = calls
            row[f"ms_loop_{v}"] = 1e3 * (med(v) - med("store")) / calls
            row[f"ms_other_{v}"] = 1e3 * (med(v, "other") - med("store", "other")) / calls
            # paired: per repeat, against the store run of the same round
            row[f"ms_paired_{v}"] = 1e3 * statistics.median(
                (c["loop"] - s["loop"]) / calls for c, s in zip(results[v], results["store"])
            )
            row[f"chains_{v}"] = med(v, "chains")
            row[f"strong_{v}"] = med(v, "strong")
            row[f"walks_{v}"] = med(v, "walks")
        row["overhead100"] = med("chains") / med("none")
        row["overhead100_paired"] = h.paired(results, "chains", "none")
        row["store_ratio"] = med("store") / med("none")
        table.append(row)

    print()
    print(f"machine:  nproc {h.nproc()}, CPU {h.cpu_model()}, load avg {h.loadavg()} (at end)")
    print(
        f"runs:     {args.steps} steps each, {args.repeats} repeats (+{args.warmup} "
        f"warm-up), drag K = 1000 N/m, V = 0.5 m/s, single rank; medians"
    )
    print()
    print("beds and loop times (s, medians):\n")
    print(
        h.markdown(
            [
                {
                    "bed": r["size"],
                    "grains": r["atoms"],
                    "contacts": f"{r['contacts']:.0f}",
                    "c/grain": f"{r['contacts_per_grain']:.2f}",
                    "settle": f"{r['settle_wall']:.0f} s/{r['settle_ranks']}r",
                    "none": f"{r['loop_none']:.3f}",
                    "store": f"{r['loop_store']:.3f}",
                    "ch/100": f"{r['loop_chains']:.3f}",
                    "ch/10": f"{r['loop_chains10']:.3f}",
                    "others": f"{r['busiest']:.2f}",
                }
                for r in table
            ]
        )
    )
    print(
        "per call of compute force/chains (ms): from the loop times (chainsX - store) "
        "/ calls, medians and paired; from LIGGGHTS 'Other' time\n"
    )
    print(
        h.markdown(
            [
                {
                    "bed": r["size"],
                    "contacts": f"{r['contacts']:.0f}",
                    "strong": f"{r['strong_chains10']:.0f}",
                    "chains": f"{r['chains_chains10']:.0f}",
                    "walks": f"{r['walks_chains10']:.0f}",
                    "every100": f"{r['ms_loop_chains']:.2f}",
                    "paired": f"{r['ms_paired_chains']:.2f}",
                    "other": f"{r['ms_other_chains']:.2f}",
                    "every10": f"{r['ms_loop_chains10']:.2f}",
                    "paired/10": f"{r['ms_paired_chains10']:.2f}",
                    "other/10": f"{r['ms_other_chains10']:.2f}",
                }
                for r in table
            ]
        )
    )
    print("overhead (ratios of median loop times)\n")
    print(
        h.markdown(
            [
                {
                    "bed": r["size"],
                    "store/none": f"{r['store_ratio']:.4f}",
                    "ch100/none": f"{r['overhead100']:.4f}",
                    "paired": f"{r['overhead100_paired']:.4f}",
                }
                for r in table
            ]
        )
    )
    if len(table) >= 2:
        a, b = table[0], table[-1]
        ratio_c = b["contacts"] / a["contacts"]
        ratio_t = b["ms_other_chains10"] / a["ms_other_chains10"]
        print(
            f"growth: contacts x{ratio_c:.2f} from {a['size']} to {b['size']}, "
            f"per-call time ('other', every 10) x{ratio_t:.2f}: "
            f"{ratio_t / ratio_c:.2f} x linear"
        )
    big = table[-1]
    ms = big["ms_other_chains10"]
    busy = max(r["busiest"] for r in table) > h.CONTENTION
    tag = " (unreliable: the machine was busy)" if busy else ""
    print(
        f"target <= {TARGET_MS:.0f} ms per call at {big['atoms']} grains: "
        f"{'MET' if ms <= TARGET_MS else 'NOT MET'}{tag}; {ms:.2f} ms "
        f"('other', every 10), {big['ms_loop_chains10']:.2f} ms (loop, every 10), "
        f"{big['ms_loop_chains']:.2f} ms (loop, every 100)"
    )
    worst = max(r["overhead100"] for r in table)
    print(
        f"target overhead <= {100 * (TARGET_OVERHEAD - 1):.0f} % at every 100 steps: "
        f"{'MET' if worst <= TARGET_OVERHEAD else 'NOT MET'}{tag}; worst "
        f"{100 * (worst - 1):+.2f} % (medians)"
    )
    with open(os.path.join(args.outdir, "bench_force_chains.json"), "w") as f:
        json.dump(table, f, indent=1)
    print(f"logs in {args.outdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
