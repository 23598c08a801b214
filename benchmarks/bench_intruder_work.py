#!/usr/bin/python3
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
       (s)  store      + compute force/chains defined, never invoked: it
                       switches on the pair style's per-contact force store
                       (fix contactproperty/atom), as intruder/work does, and
                       nothing else: (s)/(a) is what that store costs.
     --variants runs a subset (the baseline 'spring' is always included).
     The baseline has a fix ave/time 1 1 1 on the spring's tension, so every
     variant has one per-step ave/time fix. Interleaved, rotated, repeated,
     one single-rank run at a time, with a warm-up round, exactly as
     bench_virtual_spring.py does (its helpers are reused).
  3. Prints the medians, ratios (of medians, median of paired ratios, of
     minima) and the targets.

A measurement, not a test: exit status 0 whether or not a target is met.

Example:
  /usr/bin/python3 benchmarks/bench_intruder_work.py \
      --exe /tmp/bench-build/liggghts-intruder
"""

import argparse
import os
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_virtual_spring as bvs  # noqa: E402  (run_liggghts, grab, ...)

DECK = os.path.join(HERE, "in.bench_work")
K = 1000.0
V = 0.5
VARIANTS = ("spring", "store", "work1", "work1000", "audit1", "audit1000")
LABEL = {"spring": "(a) spring only",
         "store": "(s) + contact store only",
         "work1": "(b) + work, every step",
         "work1000": "(b') + work, every 1000",
         "audit1": "(c) + audit, every step",
         "audit1000": "(c') + audit, every 1000"}
SHORT = {"spring": "a", "store": "s", "work1": "b", "work1000": "b'", "audit1": "c",
         "audit1000": "c'"}
TARGETS = (("work1", 1.03), ("audit1", 1.60))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--exe", default=os.environ.get(
        "LIGGGHTS_INTRUDER", os.path.join(bvs.REPO, "build", "liggghts-intruder")))
    p.add_argument("--outdir", default=os.path.join(HERE, "out"))
    p.add_argument("--restart", default=None,
                   help="settled bed (default OUTDIR/bench_bed.restart)")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--warmup", type=int, default=1)
    p.add_argument("--max-wait", type=float, default=20.0)
    p.add_argument("--variants", default=",".join(VARIANTS),
                   help="comma-separated subset of " + ",".join(VARIANTS))
    p.add_argument("--tag", default="work", help="prefix of the log names")
    args = p.parse_args()
    chosen = [v for v in VARIANTS if v in args.variants.split(",") or v == "spring"]
    args.exe = os.path.abspath(args.exe)
    args.outdir = os.path.abspath(args.outdir)
    restart = args.restart or os.path.join(args.outdir, "bench_bed.restart")
    if not os.path.exists(restart):
        sys.exit(f"no bed at {restart}: run bench_virtual_spring.py first")
    if not os.access(args.exe, os.X_OK):
        sys.exit(f"no executable driver at {args.exe}")

    print("# compute intruder/work loop-time benchmark")
    print(f"# driver    {args.exe}")
    print(f"# machine   nproc {bvs.nproc()}, CPU {bvs.cpu_model()}, "
          f"load avg {bvs.loadavg()} (at start)")
    print(f"# bed       {restart}")
    print(f"# runs      {args.warmup} warm-up + {args.repeats} timed rounds of "
          f"{args.steps} steps per variant, single rank, one at a time", flush=True)

    variants = tuple(chosen)
    results = {v: [] for v in variants}
    version = "unknown"
    common = {"restart": restart, "nsteps": args.steps, "K": K, "V": V,
              "thermo": 500}
    nv = len(variants)
    for r in range(args.warmup + args.repeats):
        timed = r >= args.warmup
        order = variants[r % nv:] + variants[:r % nv]
        line = []
        for v in order:
            if args.max_wait > 0:
                bvs.wait_for_quiet(args.max_wait)
            name = f"{args.tag}_{v}_{'r%d' % (r - args.warmup) if timed else 'warmup%d' % r}"
            text, _, others = bvs.run_liggghts(args.exe, DECK, name, args.outdir,
                                               dict(common, variant=v))
            version = bvs.liggghts_version(text)
            num = r"([-+0-9.eE]+)"
            res = {"loop": bvs.grab(r"^Loop time of " + num, text, "'Loop time of'"),
                   "builds": bvs.grab(r"^Neighbor list builds = (\d+)", text,
                                      "neighbor list builds", int),
                   "value": bvs.grab(r"^WORK .* value " + num, text, "the WORK line"),
                   "other": bvs.grab(r"^Other\s+time \(%\) = " + num, text, "Other"),
                   "pair": bvs.grab(r"^Pair\s+time \(%\) = " + num, text, "Pair"),
                   "others": others}
            if timed:
                results[v].append(res)
            line.append(f"{v} {res['loop']:.3f} s [others {others:.2f}]")
        tag = f"round {r - args.warmup + 1}/{args.repeats}" if timed else "warm-up"
        print(f"#   {tag:12s} " + ", ".join(line), flush=True)

    med = {v: statistics.median(x["loop"] for x in results[v]) for v in variants}
    low = {v: min(x["loop"] for x in results[v]) for v in variants}

    def paired(num, den):
        return statistics.median(n["loop"] / d["loop"]
                                 for n, d in zip(results[num], results[den]))

    print()
    print(f"LIGGGHTS: {version}")
    print(f"machine:  nproc {bvs.nproc()}, CPU {bvs.cpu_model()}, "
          f"load avg {bvs.loadavg()} (at end)")
    print(f"runs:     {args.steps} steps each, {args.repeats} repeats, "
          f"K = {K:g} N/m, V = {V:g} m/s, 10 000-grain bed")
    print()
    hdr = (f"{'variant':26s} {'median':>8s} {'min':>8s} {'max':>8s}   "
           f"{'pair':>7s} {'other':>7s} {'builds':>6s} {'others':>7s}  last value")
    print("loop time (s); pair/other: medians of the LIGGGHTS breakdown (s; the "
          "compute and its fix are in 'other');")
    print("builds: neighbour-list builds; others: cores kept busy by other "
          "processes; last value: f_out at the end")
    print(hdr)
    print("-" * len(hdr))
    for v in variants:
        loops = [x["loop"] for x in results[v]]
        md = {k: statistics.median(x[k] for x in results[v])
              for k in ("pair", "other", "builds", "others")}
        print(f"{LABEL[v]:26s} {med[v]:8.3f} {min(loops):8.3f} {max(loops):8.3f}   "
              f"{md['pair']:7.3f} {md['other']:7.3f} {md['builds']:6.0f} "
              f"{md['others']:7.2f}  {results[v][-1]['value']:.4g}")
    print()
    print(f"{'ratio':12s} {'of medians':>11s} {'median of paired':>17s} "
          f"{'of minima':>10s}")
    for num, den in (("store", "spring"), ("work1", "spring"),
                     ("work1000", "spring"), ("work1", "work1000"),
                     ("work1000", "store"), ("audit1", "spring"),
                     ("audit1000", "spring"), ("audit1", "audit1000")):
        if num not in results or den not in results:
            continue
        name = f"({SHORT[num]})/({SHORT[den]})"
        print(f"{name:12s} {med[num] / med[den]:11.4f} {paired(num, den):17.4f} "
              f"{low[num] / low[den]:10.4f}")
    print()
    busiest = max(x["others"] for v in variants for x in results[v])
    for v, target in TARGETS:
        if v not in results:
            continue
        ratio = med[v] / med["spring"]
        verdict = "MET" if ratio <= target else "NOT MET"
        if busiest > bvs.CONTENTION:
            verdict += " (unreliable: the machine was busy)"
        print(f"target ({SHORT[v]})/(a) <= {target:.2f}: {verdict}; {ratio:.4f} "
              f"from the medians, {paired(v, 'spring'):.4f} paired")
    if busiest > bvs.CONTENTION:
        print(f"WARNING: other processes kept up to {busiest:.2f} cores busy during "
              f"the timed runs")
    print(f"logs in {args.outdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
