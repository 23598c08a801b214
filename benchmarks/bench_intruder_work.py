#!/usr/bin/env python3
"""Loop-time cost of compute intruder/work in a settled granular bed.

The issue's targets, against a drag with the spring only:
  compute intruder/work evaluated every step           (b)/(a) <= 1.03
  the same with audit yes, evaluated every step        (c)/(a) <= 1.60

What it does:
  1. Reuses the 10 000-grain bed of bench_virtual_spring.py
     (benchmarks/out/bench_bed.restart; run that script first, or pass
     --restart).
  2. From that restart runs the same number of steps in five variants (deck
     in.bench_work; the base wall/gran has store_force yes in all of them,
     as the compute requires):
       (a)  spring     fix virtual/spring k 1000 velocity 0.5 only;
       (b)  work1      + compute w intr intruder/work spring pull, evaluated
                       every step by fix ave/time 1 1 1 c_w[9];
       (b') work1000   + the same compute, evaluated every 1000 steps
                       (fix ave/time 1000 1 1000): its internal fix
                       intruder/work/state still runs every step, so
                       (b')/(a) is the cost of the per-step state and
                       (b)/(b') that of evaluating the vector every step;
       (c)  audit1     + compute ... audit yes, evaluated every step;
       (c') audit1000  + compute ... audit yes, evaluated every 1000 steps;
       (s)  store      + compute force/chains defined with every 1000000,
                       never invoked (its internal fix collects the contacts
                       only on steps that are multiples of that): what
                       defining the compute costs.
     --variants runs a subset (the baseline 'spring' is always included).
     The baseline has a fix ave/time 1 1 1 on the spring's tension, so every
     variant has one per-step ave/time fix. Interleaved, rotated, repeated,
     one single-rank run at a time, with a warm-up round, exactly as
     bench_virtual_spring.py does (benchmarks/_harness.py).
  3. Prints the medians, ratios (of medians, median of paired ratios, of
     minima) and the targets.

A measurement, not a test: exit status 0 whether or not a target is met.

Example:
  .venv/bin/python benchmarks/bench_intruder_work.py   # --exe DRIVER for another build
"""

import argparse
import os
import sys

import _harness as h

DECK = h.HERE / "in.bench_work"
K = 1000.0
V = 0.5
VARIANTS = ("spring", "store", "work1", "work1000", "audit1", "audit1000")
LABEL = {
    "spring": "(a) spring only",
    "store": "(s) + contact store only",
    "work1": "(b) + work, every step",
    "work1000": "(b') + work, every 1000",
    "audit1": "(c) + audit, every step",
    "audit1000": "(c') + audit, every 1000",
}
SHORT = {
    "spring": "a",
    "store": "s",
    "work1": "b",
    "work1000": "b'",
    "audit1": "c",
    "audit1000": "c'",
}
TARGETS = (("work1", 1.03), ("audit1", 1.60))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    h.add_common_arguments(p)
    p.add_argument("--restart", default=None, help="settled bed (default OUTDIR/bench_bed.restart)")
    h.add_round_arguments(p, steps=2000, repeats=5)
    p.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help="comma-separated subset of " + ",".join(VARIANTS),
    )
    p.add_argument("--tag", default="work", help="prefix of the log names")
    args = p.parse_args()
    chosen = [v for v in VARIANTS if v in args.variants.split(",") or v == "spring"]
    restart = args.restart or os.path.join(os.path.abspath(args.outdir), "bench_bed.restart")
    if not os.path.exists(restart):
        sys.exit(f"no bed at {restart}: run bench_virtual_spring.py first")
    h.resolve(args, "compute intruder/work loop-time benchmark")
    print(f"# bed       {restart}")
    print(
        f"# runs      {args.warmup} warm-up + {args.repeats} timed rounds of "
        f"{args.steps} steps per variant, single rank, one at a time",
        flush=True,
    )

    version = "unknown"
    common = {"restart": restart, "nsteps": args.steps, "K": K, "V": V, "thermo": 500}

    def run(v, tag):
        nonlocal version
        text, _, others = h.run_liggghts(
            args.exe, DECK, f"{args.tag}_{v}_{tag}", args.outdir, dict(common, variant=v)
        )
        version = h.liggghts_version(text)
        return {
            **h.loop_breakdown(text, ("Pair", "Other")),
            "value": h.grab(r"^WORK .* value " + h.NUM, text, "the WORK line"),
            "others": others,
        }

    results = h.interleaved(chosen, args.warmup, args.repeats, args.max_wait, run)
    med = {v: h.median(results, v) for v in results}

    h.print_summary_head(version, args, f"K = {K:g} N/m, V = {V:g} m/s, 10 000-grain bed")
    print()
    print(
        h.variant_table(
            results,
            LABEL,
            {
                "pair": ("pair", ".3f"),
                "other": ("other", ".3f"),
                "builds": ("builds", ".0f"),
                "others": ("others", ".2f"),
                "value": ("value", ".4g"),
            },
            caption="loop time (s); pair/other: medians of the LIGGGHTS breakdown (s; the compute and "
            "its fix are in 'other'); builds: neighbour-list builds; others: cores kept busy by "
            "other processes; value: f_out at the end (median)",
        )
    )
    print(
        h.ratio_table(
            results,
            (
                ("store", "spring"),
                ("work1", "spring"),
                ("work1000", "spring"),
                ("work1", "work1000"),
                ("work1000", "store"),
                ("audit1", "spring"),
                ("audit1000", "spring"),
                ("audit1", "audit1000"),
            ),
            SHORT,
        )
    )
    for v, target in TARGETS:
        if v in results:
            h.target_line(
                f"({SHORT[v]})/(a)",
                med[v] / med["spring"],
                target,
                h.paired(results, v, "spring"),
                results,
            )
    return h.finish(results, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
