#!/usr/bin/python3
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

Uses only the Python standard library. Example:
  /usr/bin/python3 benchmarks/bench_virtual_spring.py \
      --exe /tmp/bench-build/liggghts-intruder
"""

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SETTLE_DECK = os.path.join(HERE, "in.bench_settle")
DRAG_DECK = os.path.join(HERE, "in.bench_drag")

DT = 2e-5            # s, the timestep of both decks (Rayleigh time ~1.4e-4 s)
K = 1000.0           # N/m, spring stiffness
V = 0.5              # m/s, tether velocity
TARGET = 1.02        # (d)/(a), the fix's own cost, must not exceed this
CONTENTION = 0.1     # cores used by other processes above which we warn

VARIANTS = ("none", "ours", "stock", "still")
LABEL = {"none": "(a) no spring",
         "ours": "(b) fix virtual/spring",
         "stock": "(c) addforce + variable",
         "still": "(d) virtual/spring V=0"}


# --------------------------------------------------------------------------
# running LIGGGHTS
# --------------------------------------------------------------------------

def busy_cpu_seconds():
    """CPU seconds spent busy by the whole machine since boot (/proc/stat)."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal [guest guest_nice]
    busy = sum(fields[i] for i in (0, 1, 2, 5, 6, 7) if i < len(fields))
    return busy / os.sysconf("SC_CLK_TCK")


def wait_for_quiet(max_wait):
    """Wait (at most max_wait s) until the machine is idle; return the load.

    Samples the machine-wide busy time over 1 s windows while nothing of ours
    runs, and returns as soon as a window shows less than CONTENTION cores
    busy. Returns the last sample (in cores) either way.
    """
    deadline = time.monotonic() + max_wait
    while True:
        busy0, t0 = busy_cpu_seconds(), time.monotonic()
        time.sleep(1.0)
        load = (busy_cpu_seconds() - busy0) / (time.monotonic() - t0)
        if load < CONTENTION or time.monotonic() >= deadline:
            return load


def run_liggghts(exe, deck, name, workdir, variables):
    """Run one single-rank LIGGGHTS job; return (log text, wall s, others).

    The log and screen files are kept in workdir as NAME.log / NAME.screen
    (the screen goes to a file: '-screen none' crashes with fix insert/pack,
    and errors can be lost from buffered output, so the log is the record).

    'others' is the average number of cores that everything except this run
    kept busy while it ran (machine-wide busy time from /proc/stat minus the
    run's own CPU time, over its wall time): a contention indicator, since
    on a shared machine the loop time of a run grows with it.
    """
    log = os.path.join(workdir, name + ".log")
    screen = os.path.join(workdir, name + ".screen")
    cmd = [exe, "-in", deck, "-log", log, "-screen", screen]
    for key, value in variables.items():
        cmd += ["-var", key, str(value)]
    own0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    busy0 = busy_cpu_seconds()
    start = time.monotonic()
    proc = subprocess.run(cmd, cwd=workdir, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - start
    busy = busy_cpu_seconds() - busy0
    own1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = (own1.ru_utime - own0.ru_utime) + (own1.ru_stime - own0.ru_stime)
    others = max(0.0, busy - own) / wall
    text = open(log).read() if os.path.exists(log) else ""
    if proc.returncode != 0 or "ERROR" in text:
        tail = "\n".join(text.splitlines()[-15:])
        sys.exit(f"LIGGGHTS run '{name}' failed (exit {proc.returncode}); "
                 f"see {log}\n{tail}\n{proc.stderr}")
    return text, wall, others


def grab(pattern, text, what, cast=float):
    """The first group of the last match of pattern in text."""
    found = re.findall(pattern, text, re.MULTILINE)
    if not found:
        sys.exit(f"could not find {what} in a LIGGGHTS log")
    return cast(found[-1])


def parse_drag_log(text):
    """Loop time and its breakdown from a log of in.bench_drag."""
    num = r"([-+0-9.eE]+)"
    out = {"loop": grab(r"^Loop time of " + num, text, "'Loop time of'"),
           "builds": grab(r"^Neighbor list builds = (\d+)", text,
                          "the neighbor list builds", int),
           "dx": grab(r"^DRAG .* intruder_dx " + num, text, "the DRAG line"),
           "tension": grab(r"^DRAG .* tension " + num, text, "the DRAG line")}
    for part in ("Pair", "Neigh", "Comm", "Outpt", "Other"):
        out[part.lower()] = grab(rf"^{part}\s+time \(%\) = " + num, text,
                                 f"the {part} time")
    return out


# --------------------------------------------------------------------------
# step 1: the settled bed
# --------------------------------------------------------------------------

def settle(args, restart, info_file):
    """Settle the bed (or reuse it); return its description (a dict)."""
    wanted = {"natoms": args.grains, "lx": args.footprint, "ly": args.footprint,
              "hins": args.insert_height, "nsettle": args.settle_steps}
    if os.path.exists(restart) and not args.resettle:
        try:
            with open(info_file) as f:
                info = json.load(f)
        except (OSError, ValueError):
            info = None
        if info is not None and info.get("params") == wanted:
            info["reused"] = True
            return info
        print(f"# {restart} exists but was made with other parameters "
              f"(or {os.path.basename(info_file)} is missing): settling anew")

    print(f"# settling {args.grains} grains ({args.settle_steps} steps) ...",
          flush=True)
    text, wall, _ = run_liggghts(args.exe, SETTLE_DECK, "settle", args.outdir,
                                 dict(wanted, restart=restart, thermo=1000))
    m = re.search(r"^SETTLED atoms (\d+) ke_total (\S+) J bed_top (\S+) m "
                  r"intruder_z (\S+) m", text, re.MULTILINE)
    if not m:
        sys.exit("the settle log has no SETTLED line; see "
                 + os.path.join(args.outdir, "settle.log"))
    info = {"params": wanted,
            "atoms": int(m.group(1)),
            "ke_total": float(m.group(2)),
            "bed_top": float(m.group(3)),
            "intruder_z": float(m.group(4)),
            "sim_time": (1 + args.settle_steps) * DT,   # 'run 1' inserts
            "wall": wall,
            "loop": grab(r"^Loop time of ([-+0-9.eE]+)", text, "'Loop time of'"),
            "version": liggghts_version(text)}
    with open(info_file, "w") as f:
        json.dump(info, f, indent=1)
    info["reused"] = False
    return info


# --------------------------------------------------------------------------
# the machine
# --------------------------------------------------------------------------

def liggghts_version(text):
    m = re.search(r"^LIGGGHTS \(Version.*$", text, re.MULTILINE)
    return m.group(0) if m else "unknown"


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def nproc():
    try:
        return len(os.sched_getaffinity(0))   # what `nproc` prints
    except AttributeError:
        return os.cpu_count()


def loadavg():
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


# --------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------

def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--exe", default=os.environ.get(
        "LIGGGHTS_INTRUDER", os.path.join(REPO, "build", "liggghts-intruder")),
        help="the liggghts-intruder driver (default: $LIGGGHTS_INTRUDER or "
             "build/liggghts-intruder)")
    p.add_argument("--outdir", default=os.path.join(HERE, "out"),
                   help="scratch directory for the restart and the logs "
                        "(default: benchmarks/out, git-ignored)")
    p.add_argument("--steps", type=int, default=2000,
                   help="steps per timed run (default 2000)")
    p.add_argument("--repeats", type=int, default=5,
                   help="timed rounds of the four variants (default 5)")
    p.add_argument("--warmup", type=int, default=1,
                   help="untimed rounds run first (default 1)")
    p.add_argument("--max-wait", type=float, default=20.0,
                   help="before each run, wait up to this many seconds for "
                        "other processes to go idle (default 20; 0: don't wait)")
    p.add_argument("--resettle", action="store_true",
                   help="settle a new bed even if the restart exists")
    p.add_argument("--grains", type=int, default=10000,
                   help="grains in the bed, the intruder included (default 10000)")
    p.add_argument("--footprint", type=float, default=0.2,
                   help="side of the square periodic footprint, m (default 0.2)")
    p.add_argument("--insert-height", type=float, default=0.45,
                   help="height of the insertion region and box, m (default 0.45)")
    p.add_argument("--settle-steps", type=int, default=25000,
                   help="steps of settling after insertion (default 25000 = 0.5 s)")
    args = p.parse_args()

    args.exe = os.path.abspath(args.exe)
    args.outdir = os.path.abspath(args.outdir)
    if not os.access(args.exe, os.X_OK):
        sys.exit(f"no executable driver at {args.exe} (use --exe)")
    if args.repeats < 1 or args.steps < 1:
        sys.exit("--repeats and --steps must be >= 1")
    os.makedirs(args.outdir, exist_ok=True)

    print("# fix virtual/spring loop-time benchmark")
    print(f"# driver    {args.exe}")
    print(f"# machine   nproc {nproc()}, CPU {cpu_model()}")
    print(f"# load avg  {loadavg()} (at start)")

    # -- 1. the settled bed ------------------------------------------------
    restart = os.path.join(args.outdir, "bench_bed.restart")
    bed = settle(args, restart, os.path.join(args.outdir, "bench_bed.json"))
    how = (f"reused (it took {bed['wall']:.0f} s wall when made)" if bed["reused"]
           else f"took {bed['wall']:.0f} s wall")
    print(f"# bed       {bed['atoms']} grains (intruder = atom 1), "
          f"{args.footprint:g} x {args.footprint:g} m periodic footprint, "
          f"top at {bed['bed_top']:.3f} m, intruder centre at z = "
          f"{bed['intruder_z']:.4f} m")
    print(f"# settling  {bed['sim_time']:.3f} s simulated "
          f"({args.settle_steps} + 1 steps of {DT:g} s), {how}")
    print(f"# final KE  {bed['ke_total']:.3e} J in total "
          f"(translational + rotational), {bed['ke_total'] / bed['atoms']:.2e} J/grain")
    print(f"# restart   {restart}")

    # -- 2. the interleaved runs -------------------------------------------
    # Round r runs the variants rotated by r: (a b c d), (b c d a), ...
    results = {v: [] for v in VARIANTS}      # timed rounds only, in round order
    version = bed.get("version", "unknown")
    drag_vars = {"restart": restart, "nsteps": args.steps, "K": K, "V": V,
                 "thermo": 500}
    total = args.warmup + args.repeats
    print(f"# runs      {args.warmup} warm-up + {args.repeats} timed rounds of "
          f"{args.steps} steps ({args.steps * DT:g} s simulated) per variant, "
          f"single rank, one at a time", flush=True)
    for r in range(total):
        timed = r >= args.warmup
        nv = len(VARIANTS)
        order = VARIANTS[r % nv:] + VARIANTS[:r % nv]
        line = []
        for v in order:
            if args.max_wait > 0:
                wait_for_quiet(args.max_wait)
            name = f"drag_{v}_{'r%d' % (r - args.warmup) if timed else 'warmup%d' % r}"
            text, _, others = run_liggghts(args.exe, DRAG_DECK, name,
                                           args.outdir, dict(drag_vars, variant=v))
            version = liggghts_version(text)
            res = parse_drag_log(text)
            res["others"] = others
            if timed:
                results[v].append(res)
            line.append(f"{v} {res['loop']:.3f} s [others {others:.2f}]")
        tag = f"round {r - args.warmup + 1}/{args.repeats}" if timed else "warm-up"
        print(f"#   {tag:12s} " + ", ".join(line), flush=True)

    # -- 3. the table --------------------------------------------------------
    med = {v: statistics.median(x["loop"] for x in results[v]) for v in VARIANTS}

    def paired(num, den):
        return statistics.median(n["loop"] / d["loop"]
                                 for n, d in zip(results[num], results[den]))

    print()
    print(f"LIGGGHTS: {version}")
    print(f"machine:  nproc {nproc()}, CPU {cpu_model()}, load avg {loadavg()} (at end)")
    print(f"bed:      {bed['atoms']} grains, settled {bed['sim_time']:.3f} s, "
          f"final KE {bed['ke_total']:.3e} J")
    print(f"runs:     {args.steps} steps each, {args.repeats} repeats, "
          f"K = {K:g} N/m, V = {V:g} m/s")
    print()
    hdr = (f"{'variant':26s} {'median':>8s} {'min':>8s} {'max':>8s}   "
           f"{'pair':>7s} {'neigh':>7s} {'other':>7s}  {'builds':>6s} "
           f"{'dx (mm)':>8s} {'T (N)':>8s} {'others':>7s}")
    print("loop time (s) over the repeats; pair/neigh/other: medians of the "
          "LIGGGHTS breakdown (s);")
    print("builds: neighbor list builds; dx, T: intruder displacement and tension "
          "at the end;")
    print("others: cores kept busy by other processes during the run "
          "(all columns after max are medians)")
    print(hdr)
    print("-" * len(hdr))
    for v in VARIANTS:
        loops = [x["loop"] for x in results[v]]
        part = {k: statistics.median(x[k] for x in results[v])
                for k in ("pair", "neigh", "other", "builds", "dx", "tension",
                          "others")}
        print(f"{LABEL[v]:26s} {med[v]:8.3f} {min(loops):8.3f} {max(loops):8.3f}   "
              f"{part['pair']:7.3f} {part['neigh']:7.3f} {part['other']:7.3f}  "
              f"{part['builds']:6.0f} {1e3 * part['dx']:8.3f} {part['tension']:8.3f} "
              f"{part['others']:7.2f}")
    print()
    # The minimum is added as a cross-check: interference only ever adds
    # time, so on a shared machine the fastest run is the least disturbed.
    low = {v: min(x["loop"] for x in results[v]) for v in VARIANTS}
    print(f"{'ratio':10s} {'of medians':>11s} {'median of paired':>17s} "
          f"{'of minima':>10s}")
    for num, den in (("still", "none"), ("ours", "none"), ("stock", "none"),
                     ("ours", "stock")):
        name = f"({LABEL[num][1]})/({LABEL[den][1]})"
        print(f"{name:10s} {med[num] / med[den]:11.4f} {paired(num, den):17.4f} "
              f"{low[num] / low[den]:10.4f}")
    print()
    ratio = med["still"] / med["none"]
    verdict = "MET" if ratio <= TARGET else "NOT MET"
    busiest = max(x["others"] for v in VARIANTS for x in results[v])
    if busiest > CONTENTION:
        verdict += " (unreliable: the machine was busy, see the warning)"
    print(f"target (d)/(a) <= {TARGET:.2f} (the fix's own cost): {verdict}; "
          f"{ratio:.4f} from the medians, {paired('still', 'none'):.4f} paired")
    print(f"(b)/(a) = {med['ours'] / med['none']:.4f} (a real drag: the fix plus "
          f"the extra neighbour-list rebuilds), (b)/(c) = "
          f"{med['ours'] / med['stock']:.4f} (ours against the stock spring)")
    if busiest > CONTENTION:
        print(f"WARNING: other processes kept up to {busiest:.2f} cores busy during "
              f"the timed runs; loop times on a shared machine vary with that (and "
              f"with load this script cannot see, e.g. on a VM's host), so the "
              f"ratios are unreliable: re-run on a quiet machine")
    print(f"logs in {args.outdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
