#!/usr/bin/env python3
"""Cost of compute force/chains on settled beds of ~7 500, 15 000 and 30 000 grains.

The issue's targets: <= 50 ms per call at 30 000 grains, and <= 5 % loop-time
overhead when the chains are evaluated every 100 steps.

What it does:
  1. Settles (or reuses) one packing per size with inputs/settle.in
     -var setup parametric (10 mm grains +-10 %, periodic in x and y, the
     intruder created first at z = 0.1 m and held out of the integrator
     while the bed settles), run through intruder.runs.run_stage() into
     benchmarks/out/chains_bed_NXxNY/. The sizes keep the cover (0.2 m of
     grains above the intruder: a 0.3 m deep bed) and change the footprint:
     15 x 15, 21 x 21 and 30 x 30 diameters give ~7 600, ~14 900 and
     ~30 500 grains. Seeds 10007 / 10009 (packing 0).
  2. From each packing runs N steps (default 1000) of a drag (fix
     virtual/spring K = 1000 N/m, V = 0.5 m/s, in every variant) in four
     variants, deck in.bench_chains:
       none      no force/chains compute;
       store     the compute defined with every 100, never invoked: the cost
                 of the per-contact force store it switches on;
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
  .venv/bin/python benchmarks/bench_force_chains.py \
      --exe /tmp/bench-build/liggghts-intruder
"""

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

import _harness as h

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


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    h.add_common_arguments(p, inputs=True)
    h.add_round_arguments(p, steps=1000, repeats=4)
    p.add_argument("--settle-ranks", type=int, default=1,
                   help="MPI ranks for settling the beds (default 1)")
    p.add_argument("--sizes", default=",".join(f"{a}x{b}" for a, b in SIZES),
                   help="footprints in diameters (default 15x15,21x21,30x30)")
    args = p.parse_args()
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    h.resolve(args, "compute force/chains cost benchmark")

    beds = []
    for nx, ny in sizes:
        folder = Path(args.outdir) / f"chains_bed_{nx}x{ny}"
        variables = {"setup": "parametric", "n_cells_x": nx, "n_cells_y": ny, "cover": COVER, **SEEDS}
        meta = h.settled(folder, variables, f"the {nx} x {ny} bed", args.settle_ranks, args.exe,
                         args.max_wait, args.inputs)
        s = meta["summary"]
        how = "reused" if meta["reused"] else "settled now"
        print(f"# bed {nx}x{ny}: {meta.get('grain_count')} grains, cover {COVER} m, "
              f"settle {s.get('settle_time_s')} s simulated, "
              f"{meta['wall_time_s']:.0f} s wall on {meta['ranks']} rank(s) ({how}), "
              f"phi {s.get('solid_fraction_window', float('nan')):.3f}, "
              f"sigma_zz {s.get('vertical_stress_at_intruder_Pa', float('nan')):.0f} Pa",
              flush=True)
        beds.append((nx, ny, folder, meta))

    table = []
    for nx, ny, folder, meta in beds:
        common = {"inputs": args.inputs, "packing": str(folder / "packing.restart"),
                  "n_cells_x": nx, "n_cells_y": ny, "cover": COVER,
                  "nsteps": args.steps}

        def run(v, tag):
            name = f"chains_{nx}x{ny}_{v}_{tag}"
            cfile = os.path.join(args.outdir, name + ".chains")
            if os.path.exists(cfile):
                os.remove(cfile)
            text, _, others = h.run_liggghts(args.exe, DECK, name, args.outdir,
                                             dict(common, variant=v, chainsfile=cfile))
            # the timed run is the first 'Loop time' block; the second is
            # the 'run 0' that counts the contacts
            first = text.index("Loop time of")
            second = text.find("Loop time of", first + 1)
            timed_text = text[:second] if second > 0 else text
            res = {**h.loop_breakdown(timed_text, ("Pair", "Other")),
                   "atoms": h.grab(r"^CHAINS .* atoms (\d+)", text, "atoms", int),
                   "contacts": h.grab(r"^CHAINS .* contacts " + h.NUM, text, "contacts"),
                   "calls": calls_in(cfile) if v in EVERY else 0,
                   "others": others}
            if v in EVERY:
                last = open(cfile).read().split("\n")
                last = [x for x in last if x.strip() and not x.startswith("#")][-1].split()
                res["chains"], res["strong"], res["walks"] = (float(last[1]), float(last[2]),
                                                              float(last[3]))
            return res

        results = h.interleaved(VARIANTS, args.warmup, args.repeats, args.max_wait, run,
                                label=f"{nx}x{ny} ")

        def med(v, key="loop"):
            return h.median(results, v, key)

        row = {"size": f"{nx}x{ny}", "atoms": results["none"][0]["atoms"],
               "contacts": med("none", "contacts"),
               "contacts_per_grain": med("none", "contacts") / results["none"][0]["atoms"],
               "settle_wall": meta["wall_time_s"], "settle_ranks": meta["ranks"],
               "settle_sim": meta["summary"].get("settle_time_s"),
               "busiest": h.busiest(results)}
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
                (c["loop"] - s["loop"]) / calls
                for c, s in zip(results[v], results["store"]))
            row[f"chains_{v}"] = med(v, "chains")
            row[f"strong_{v}"] = med(v, "strong")
            row[f"walks_{v}"] = med(v, "walks")
        row["overhead100"] = med("chains") / med("none")
        row["overhead100_paired"] = h.paired(results, "chains", "none")
        row["store_ratio"] = med("store") / med("none")
        table.append(row)

    print()
    print(f"machine:  nproc {h.nproc()}, CPU {h.cpu_model()}, "
          f"load avg {h.loadavg()} (at end)")
    print(f"runs:     {args.steps} steps each, {args.repeats} repeats (+{args.warmup} "
          f"warm-up), drag K = 1000 N/m, V = 0.5 m/s, single rank; medians")
    print()
    print("beds and loop times (s, medians):\n")
    print(h.markdown([{"bed": r["size"], "grains": r["atoms"], "contacts": f"{r['contacts']:.0f}",
                       "c/grain": f"{r['contacts_per_grain']:.2f}",
                       "settle": f"{r['settle_wall']:.0f} s/{r['settle_ranks']}r",
                       "none": f"{r['loop_none']:.3f}", "store": f"{r['loop_store']:.3f}",
                       "ch/100": f"{r['loop_chains']:.3f}", "ch/10": f"{r['loop_chains10']:.3f}",
                       "others": f"{r['busiest']:.2f}"} for r in table]))
    print("per call of compute force/chains (ms): from the loop times (chainsX - store) "
          "/ calls, medians and paired; from LIGGGHTS 'Other' time\n")
    print(h.markdown([{"bed": r["size"], "contacts": f"{r['contacts']:.0f}",
                       "strong": f"{r['strong_chains10']:.0f}", "chains": f"{r['chains_chains10']:.0f}",
                       "walks": f"{r['walks_chains10']:.0f}",
                       "every100": f"{r['ms_loop_chains']:.2f}", "paired": f"{r['ms_paired_chains']:.2f}",
                       "other": f"{r['ms_other_chains']:.2f}",
                       "every10": f"{r['ms_loop_chains10']:.2f}", "paired/10": f"{r['ms_paired_chains10']:.2f}",
                       "other/10": f"{r['ms_other_chains10']:.2f}"} for r in table]))
    print("overhead (ratios of median loop times)\n")
    print(h.markdown([{"bed": r["size"], "store/none": f"{r['store_ratio']:.4f}",
                       "ch100/none": f"{r['overhead100']:.4f}",
                       "paired": f"{r['overhead100_paired']:.4f}"} for r in table]))
    if len(table) >= 2:
        a, b = table[0], table[-1]
        ratio_c = b["contacts"] / a["contacts"]
        ratio_t = b["ms_other_chains10"] / a["ms_other_chains10"]
        print(f"growth: contacts x{ratio_c:.2f} from {a['size']} to {b['size']}, "
              f"per-call time ('other', every 10) x{ratio_t:.2f}: "
              f"{ratio_t / ratio_c:.2f} x linear")
    big = table[-1]
    ms = big["ms_other_chains10"]
    busy = max(r["busiest"] for r in table) > h.CONTENTION
    tag = " (unreliable: the machine was busy)" if busy else ""
    print(f"target <= {TARGET_MS:.0f} ms per call at {big['atoms']} grains: "
          f"{'MET' if ms <= TARGET_MS else 'NOT MET'}{tag}; {ms:.2f} ms "
          f"('other', every 10), {big['ms_loop_chains10']:.2f} ms (loop, every 10), "
          f"{big['ms_loop_chains']:.2f} ms (loop, every 100)")
    worst = max(r["overhead100"] for r in table)
    print(f"target overhead <= {100 * (TARGET_OVERHEAD - 1):.0f} % at every 100 steps: "
          f"{'MET' if worst <= TARGET_OVERHEAD else 'NOT MET'}{tag}; worst "
          f"{100 * (worst - 1):+.2f} % (medians)")
    with open(os.path.join(args.outdir, "bench_force_chains.json"), "w") as f:
        json.dump(table, f, indent=1)
    print(f"logs in {args.outdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
