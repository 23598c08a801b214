#!/usr/bin/env python3
"""Loop-time cost of fix virtual/spring in a settled granular bed.

The issue's target: the fix itself costs at most 2 % more loop time than the
same run without any spring, i.e. (d)/(a) <= 1.02 below, where (d) has the
fix present but its tether not moving. (b)/(a), a real drag, also pays for
the extra neighbour-list rebuilds the moving intruder causes; (c), the stock
addforce spring, pays the same, so (b)/(c) compares the two springs.

What it does:
  1. Settles a bed of ~10 000 grains (10 mm, Hertz, periodic in x and y, a
     wall/gran base, gravity) around an intruder, atom 1, placed on the base
     before insertion (deck in.bench_settle). The restart file is kept in the
     scratch directory and reused by later invocations (--resettle forces a
     new one).
  2. From that restart runs the same number of steps in four variants
     (deck in.bench_drag):
       (a) none   no spring at all;
       (b) ours   fix virtual/spring k 1000 velocity 0.5 on the intruder;
       (c) stock  variable T equal 1000*(x0+0.5*(step-step0)*dt-xcm(intr,x))
                  with fix addforce v_T 0 0 (the stock way to build the same
                  spring);
       (d) still  fix virtual/spring k 1000 velocity 0: the fix does all its
                  per-step work but the bed is not disturbed, so the
                  neighbour-list rebuilds are those of (a).
     The variants are interleaved, repeated R times, one single-rank run at a
     time; the order is rotated every repeat so that none of them always runs
     first or last. One discarded warm-up round precedes the timed ones.
     Before each run the script waits (up to --max-wait s) for the machine to
     go idle, and it records how many cores other processes kept busy during
     each run ('others'). On a shared machine interference, not the spring,
     dominates the spread of the loop times; 'others' sees only the part
     inside this machine (not, e.g., a busy VM host), so a run can be slow
     with 'others' near 0.
  3. Parses "Loop time of X" from each log and prints the medians, the ratios
     of the medians, the medians of the per-repeat (paired) ratios and, as a
     cross-check, the ratios of the minima; also the LIGGGHTS time breakdown
     and neighbor-list builds, which show where a difference comes from.

It is a measurement, not a test: the exit status is 0 whether or not the
target is met (non-zero only if a run fails or its log cannot be parsed).

Example (the package installed, scripts/install-python.sh):
  .venv/bin/python benchmarks/bench_virtual_spring.py   # --exe DRIVER for another build
"""

import argparse
import json
import os
import re
import sys

import _harness as h

SETTLE_DECK = h.HERE / "in.bench_settle"
DRAG_DECK = h.HERE / "in.bench_drag"

DT = 2e-5  # s, the timestep of both decks (Rayleigh time ~1.4e-4 s)
K = 1000.0  # N/m, spring stiffness
V = 0.5  # m/s, tether velocity
TARGET = 1.02  # (d)/(a), the fix's own cost, must not exceed this

VARIANTS = ("none", "ours", "stock", "still")
LABEL = {
    "none": "(a) no spring",
    "ours": "(b) fix virtual/spring",
    "stock": "(c) addforce + variable",
    "still": "(d) virtual/spring V=0",
}
SHORT = {v: LABEL[v][1] for v in VARIANTS}


def parse_drag_log(text):
    """Loop time, its breakdown and the DRAG line from a log of in.bench_drag."""
    out = h.loop_breakdown(text)
    out["dx"] = h.grab(r"^DRAG .* intruder_dx " + h.NUM, text, "the DRAG line")
    out["tension"] = h.grab(r"^DRAG .* tension " + h.NUM, text, "the DRAG line")
    return out


# --------------------------------------------------------------------------
# step 1: the settled bed
# --------------------------------------------------------------------------


def settle(args, restart, info_file):
    """Settle the bed (or reuse it); return its description (a dict)."""
    wanted = {
        "natoms": args.grains,
        "lx": args.footprint,
        "ly": args.footprint,
        "hins": args.insert_height,
        "nsettle": args.settle_steps,
    }
    if os.path.exists(restart) and not args.resettle:
        try:
            with open(info_file) as f:
                info = json.load(f)
        except (OSError, ValueError):
            info = None
        if info is not None and info.get("params") == wanted:
            info["reused"] = True
            return info
        print(
            f"# {restart} exists but was made with other parameters "
            f"(or {os.path.basename(info_file)} is missing): settling anew"
        )

    print(f"# settling {args.grains} grains ({args.settle_steps} steps) ...", flush=True)
    text, wall, _ = h.run_liggghts(
        args.exe, SETTLE_DECK, "settle", args.outdir, dict(wanted, restart=restart, thermo=1000)
    )
    m = re.search(
        r"^SETTLED atoms (\d+) ke_total (\S+) J bed_top (\S+) m " r"intruder_z (\S+) m",
        text,
        re.MULTILINE,
    )
    if not m:
        sys.exit(
            "the settle log has no SETTLED line; see " + os.path.join(args.outdir, "settle.log")
        )
    info = {
        "params": wanted,
        "atoms": int(m.group(1)),
        "ke_total": float(m.group(2)),
        "bed_top": float(m.group(3)),
        "intruder_z": float(m.group(4)),
        "sim_time": (1 + args.settle_steps) * DT,  # 'run 1' inserts
        "wall": wall,
        "loop": h.grab(r"^Loop time of ([-+0-9.eE]+)", text, "'Loop time of'"),
        "version": h.liggghts_version(text),
    }
    with open(info_file, "w") as f:
        json.dump(info, f, indent=1)
    info["reused"] = False
    return info


# --------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    h.add_common_arguments(p)
    h.add_round_arguments(p, steps=2000, repeats=5)
    p.add_argument(
        "--resettle", action="store_true", help="settle a new bed even if the restart exists"
    )
    p.add_argument(
        "--grains",
        type=int,
        default=10000,
        help="grains in the bed, the intruder included (default 10000)",
    )
    p.add_argument(
        "--footprint",
        type=float,
        default=0.2,
        help="side of the square periodic footprint, m (default 0.2)",
    )
    p.add_argument(
        "--insert-height",
        type=float,
        default=0.45,
        help="height of the insertion region and box, m (default 0.45)",
    )
    p.add_argument(
        "--settle-steps",
        type=int,
        default=25000,
        help="steps of settling after insertion (default 25000 = 0.5 s)",
    )
    args = p.parse_args()
    h.resolve(args, "fix virtual/spring loop-time benchmark")

    # -- 1. the settled bed ------------------------------------------------
    restart = os.path.join(args.outdir, "bench_bed.restart")
    bed = settle(args, restart, os.path.join(args.outdir, "bench_bed.json"))
    how = (
        f"reused (it took {bed['wall']:.0f} s wall when made)"
        if bed["reused"]
        else f"took {bed['wall']:.0f} s wall"
    )
    print(
        f"# bed       {bed['atoms']} grains (intruder = atom 1), "
        f"{args.footprint:g} x {args.footprint:g} m periodic footprint, "
        f"top at {bed['bed_top']:.3f} m, intruder centre at z = "
        f"{bed['intruder_z']:.4f} m"
    )
    print(
        f"# settling  {bed['sim_time']:.3f} s simulated "
        f"({args.settle_steps} + 1 steps of {DT:g} s), {how}"
    )
    print(
        f"# final KE  {bed['ke_total']:.3e} J in total "
        f"(translational + rotational), {bed['ke_total'] / bed['atoms']:.2e} J/grain"
    )
    print(f"# restart   {restart}")

    # -- 2. the interleaved runs -------------------------------------------
    version = bed.get("version", "unknown")
    drag_vars = {"restart": restart, "nsteps": args.steps, "K": K, "V": V, "thermo": 500}
    print(
        f"# runs      {args.warmup} warm-up + {args.repeats} timed rounds of "
        f"{args.steps} steps ({args.steps * DT:g} s simulated) per variant, "
        f"single rank, one at a time",
        flush=True,
    )

    def run(v, tag):
        nonlocal version
        text, _, others = h.run_liggghts(
            args.exe, DRAG_DECK, f"drag_{v}_{tag}", args.outdir, dict(drag_vars, variant=v)
        )
        version = h.liggghts_version(text)
        return {**parse_drag_log(text), "others": others}

    results = h.interleaved(VARIANTS, args.warmup, args.repeats, args.max_wait, run)

    # -- 3. the tables -------------------------------------------------------
    med = {v: h.median(results, v) for v in VARIANTS}
    for r in results.values():
        for x in r:
            x["dx_mm"] = 1e3 * x["dx"]
    h.print_summary_head(version, args, f"K = {K:g} N/m, V = {V:g} m/s")
    print(
        f"bed:      {bed['atoms']} grains, settled {bed['sim_time']:.3f} s, "
        f"final KE {bed['ke_total']:.3e} J"
    )
    print()
    print(
        h.variant_table(
            results,
            LABEL,
            {
                "pair": ("pair", ".3f"),
                "neigh": ("neigh", ".3f"),
                "other": ("other", ".3f"),
                "builds": ("builds", ".0f"),
                "dx_mm": ("dx (mm)", ".3f"),
                "tension": ("T (N)", ".3f"),
                "others": ("others", ".2f"),
            },
            caption="loop time (s) over the repeats; pair/neigh/other: medians of the LIGGGHTS "
            "breakdown (s); builds: neighbor list builds; dx, T: intruder displacement and "
            "tension at the end; others: cores kept busy by other processes during the run "
            "(all columns after max are medians)",
        )
    )
    print(
        h.ratio_table(
            results,
            (("still", "none"), ("ours", "none"), ("stock", "none"), ("ours", "stock")),
            SHORT,
        )
    )
    h.target_line(
        "(d)/(a) (the fix's own cost)",
        med["still"] / med["none"],
        TARGET,
        h.paired(results, "still", "none"),
        results,
    )
    print(
        f"(b)/(a) = {med['ours'] / med['none']:.4f} (a real drag: the fix plus "
        f"the extra neighbour-list rebuilds), (b)/(c) = "
        f"{med['ours'] / med['stock']:.4f} (ours against the stock spring)"
    )
    return h.finish(results, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
