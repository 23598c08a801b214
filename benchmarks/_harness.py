"""What the bench_*.py scripts share: the driver and decks, the machine's load, running
a deck and parsing its log, interleaved rounds of variants, ratio and Markdown tables.

The scripts import the installed package (scripts/install-python.sh) and this module
(their own folder is on sys.path when run as scripts):

    .venv/bin/python benchmarks/bench_virtual_spring.py [--exe build/liggghts-intruder]

The driver is found as everywhere in the package (intruder.paths.find_driver): --exe,
then $INTRUDER_DRIVER, then liggghts-intruder on PATH, then the checkout's build/; the
decks by intruder.paths.find_inputs (--inputs, $INTRUDER_INPUTS, the driver's install
prefix, the checkout's inputs/).
"""
from __future__ import annotations

import json
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from intruder.paths import find_driver, find_inputs
from intruder.stage import run_stage
from intruder.tables import markdown

HERE = Path(__file__).resolve().parent
CONTENTION = 0.1  # cores used by other processes above which a ratio is unreliable
NUM = r"([-+0-9.eE]+)"


# -- command line -------------------------------------------------------------


def add_common_arguments(parser, max_wait: float = 20.0, inputs: bool = False) -> None:
    """--exe, --outdir, --max-wait (and --inputs): the options every benchmark has."""
    parser.add_argument(
        "--exe",
        default=None,
        help="the liggghts-intruder driver (default: $INTRUDER_DRIVER, then "
        "liggghts-intruder on PATH, then the checkout's build/)",
    )
    parser.add_argument(
        "--outdir",
        default=str(HERE / "out"),
        help="scratch directory for beds and logs (default: benchmarks/out, git-ignored)",
    )
    parser.add_argument(
        "--max-wait",
        type=float,
        default=max_wait,
        help="before each run, wait up to this many seconds for other processes "
        f"to go idle (default {max_wait:g}; 0: don't wait)",
    )
    if inputs:
        parser.add_argument(
            "--inputs",
            default=None,
            help="the decks folder (default: as intruder.paths.find_inputs); the "
            "decks must match the driver's build",
        )


def add_round_arguments(parser, steps: int, repeats: int, warmup: int = 1) -> None:
    """--steps, --repeats, --warmup: the size of the interleaved rounds."""
    parser.add_argument(
        "--steps", type=int, default=steps, help=f"steps per timed run (default {steps})"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=repeats,
        help=f"timed rounds of the variants (default {repeats})",
    )
    parser.add_argument(
        "--warmup", type=int, default=warmup, help=f"untimed rounds run first (default {warmup})"
    )


def resolve(args, title: str):
    """Absolute paths for the common options, the scratch folder made, and the header
    (title, driver, decks, machine) printed."""
    try:
        args.exe = str(find_driver(args.exe))
        if hasattr(args, "inputs"):
            args.inputs = str(find_inputs(args.inputs, args.exe))
    except FileNotFoundError as e:
        sys.exit(str(e))
    if getattr(args, "repeats", 1) < 1 or getattr(args, "steps", 1) < 1:
        sys.exit("--repeats and --steps must be >= 1")
    args.outdir = os.path.abspath(args.outdir)
    os.makedirs(args.outdir, exist_ok=True)
    print(f"# {title}")
    print(f"# driver    {args.exe}")
    if hasattr(args, "inputs"):
        print(f"# decks     {args.inputs}")
    print(
        f"# machine   nproc {nproc()}, CPU {cpu_model()}, load avg {loadavg()} (at start)",
        flush=True,
    )
    return args


# -- the machine --------------------------------------------------------------


def busy_cpu_seconds() -> float:
    """CPU seconds spent busy by the whole machine since boot (/proc/stat)."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal [guest guest_nice]
    busy = sum(fields[i] for i in (0, 1, 2, 5, 6, 7) if i < len(fields))
    return busy / os.sysconf("SC_CLK_TCK")


def wait_for_quiet(max_wait: float) -> float:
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


class Contention:
    """Cores that everything except our child processes kept busy during a `with`
    block (machine-wide busy time from /proc/stat minus the children's CPU time, over
    the wall time): on a shared machine the loop time of a run grows with it."""

    def __enter__(self):
        self._own0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        self._busy0, self._t0 = busy_cpu_seconds(), time.monotonic()
        return self

    def __exit__(self, *exc):
        self.wall = time.monotonic() - self._t0
        own1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        self.own = (own1.ru_utime - self._own0.ru_utime) + (own1.ru_stime - self._own0.ru_stime)
        self.others = max(0.0, busy_cpu_seconds() - self._busy0 - self.own) / max(self.wall, 1e-9)
        return False


def liggghts_version(text: str) -> str:
    m = re.search(r"^LIGGGHTS \(Version.*$", text, re.MULTILINE)
    return m.group(0) if m else "unknown"


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def nproc() -> int:
    try:
        return len(os.sched_getaffinity(0))  # what `nproc` prints
    except AttributeError:
        return os.cpu_count()


def loadavg() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


# -- running a deck and reading its log ---------------------------------------


def run_liggghts(exe, deck, name, workdir, variables):
    """Run one single-rank LIGGGHTS job; return (log text, wall s, others).

    The log and screen files are kept in workdir as NAME.log / NAME.screen
    (the screen goes to a file: '-screen none' crashes with fix insert/pack,
    and errors can be lost from buffered output, so the log is the record).
    'others': see Contention.
    """
    log = os.path.join(workdir, name + ".log")
    screen = os.path.join(workdir, name + ".screen")
    cmd = [str(exe), "-in", str(deck), "-log", log, "-screen", screen]
    for key, value in variables.items():
        cmd += ["-var", key, str(value)]
    with Contention() as c:
        proc = subprocess.run(
            cmd, cwd=workdir, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
    text = open(log).read() if os.path.exists(log) else ""
    if proc.returncode != 0 or "ERROR" in text:
        tail = "\n".join(text.splitlines()[-15:])
        sys.exit(
            f"LIGGGHTS run '{name}' failed (exit {proc.returncode}); "
            f"see {log}\n{tail}\n{proc.stderr}"
        )
    return text, c.wall, c.others


def grab(pattern, text, what, cast=float):
    """The first group of the last match of pattern in text."""
    found = re.findall(pattern, text, re.MULTILINE)
    if not found:
        sys.exit(f"could not find {what} in a LIGGGHTS log")
    return cast(found[-1])


def loop_breakdown(text: str, parts=("Pair", "Neigh", "Comm", "Outpt", "Other")) -> dict:
    """Loop time, neighbour-list builds and LIGGGHTS' time breakdown (lower-case keys)
    of the last run in a log."""
    out = {
        "loop": grab(r"^Loop time of " + NUM, text, "'Loop time of'"),
        "builds": grab(r"^Neighbor list builds = (\d+)", text, "the neighbor list builds", int),
    }
    for part in parts:
        out[part.lower()] = grab(rf"^{part}\s+time \(%\) = " + NUM, text, f"the {part} time")
    return out


def timed_stage(stage, out, variables, ranks, exe, max_wait, inputs=None) -> dict:
    """intruder.stage.run_stage plus the contention seen during the run and the log's
    numbers (summed loop time and steps, the MPI grid)."""
    if max_wait > 0:
        wait_for_quiet(max_wait)
    with Contention() as c:
        meta = run_stage(
            stage,
            Path(out),
            variables,
            ranks=ranks,
            driver=Path(exe),
            inputs=Path(inputs) if inputs else None,
        )
    meta["others"], meta["own_cpu_s"] = c.others, c.own
    log = Path(out) / "log.liggghts"
    text = log.read_text(errors="replace") if log.exists() else ""
    loops = [float(x) for x in re.findall(r"^Loop time of " + NUM, text, re.M)]
    steps = [
        int(x) for x in re.findall(r"^Loop time of \S+ on \d+ procs for (\d+) steps", text, re.M)
    ]
    meta["loop_sum_s"] = sum(loops)
    meta["steps"] = sum(steps)
    grid = re.findall(r"^\s*(\d+ by \d+ by \d+) MPI processor grid", text, re.M)
    meta["grid"] = grid[-1] if grid else "?"
    return meta


def settled(
    out: Path, variables: dict, what: str, ranks, exe, max_wait, inputs=None, resettle: bool = False
) -> dict:
    """The settle of `variables` in folder `out`: reused when a finished one with the
    same variables is there (meta["reused"] True), else run now (timed_stage)."""
    out = Path(out)
    meta_file = out / "meta.json"
    if meta_file.exists() and (out / "packing.restart").exists() and not resettle:
        meta = json.loads(meta_file.read_text())
        same = all(meta["variables"].get(k) == str(v) for k, v in variables.items())
        if meta.get("status") == "ok" and same:
            meta["reused"] = True
            return meta
    print(f"# settling {what} on {ranks} rank(s) ...", flush=True)
    meta = timed_stage("settle", out, variables, ranks, exe, max_wait, inputs)
    if meta["status"] != "ok":
        sys.exit(f"settling {out} failed: {meta.get('error')}; see {out}/log.liggghts")
    meta["reused"] = False
    return meta


# -- interleaved rounds and their statistics ------------------------------------


def interleaved(variants, warmup: int, repeats: int, max_wait: float, run, label: str = "") -> dict:
    """Run every variant once per round, warm-up rounds first (untimed), the order rotated
    each round so that none always runs first or last. run(variant, tag) returns a dict
    with at least 'loop' and 'others'; tag names the round (warmup0, r0, r1, ...).
    Returns {variant: [result of each timed round, in round order]}."""
    variants = tuple(variants)
    results = {v: [] for v in variants}
    nv = len(variants)
    for r in range(warmup + repeats):
        timed = r >= warmup
        order = variants[r % nv :] + variants[: r % nv]
        line = []
        for v in order:
            if max_wait > 0:
                wait_for_quiet(max_wait)
            res = run(v, f"r{r - warmup}" if timed else f"warmup{r}")
            if timed:
                results[v].append(res)
            line.append(f"{v} {res['loop']:.3f} s [others {res['others']:.2f}]")
        tag = f"round {r - warmup + 1}/{repeats}" if timed else "warm-up"
        print(f"#   {label}{tag:12s} " + ", ".join(line), flush=True)
    return results


def median(results: dict, variant, key: str = "loop") -> float:
    return statistics.median(x[key] for x in results[variant])


def paired(results: dict, num, den, key: str = "loop") -> float:
    """Median over the rounds of the same-round ratio num/den."""
    return statistics.median(n[key] / d[key] for n, d in zip(results[num], results[den]))


def busiest(results: dict) -> float:
    """The most cores other processes kept busy during any timed run."""
    return max(x["others"] for rs in results.values() for x in rs)


def ratio_table(results: dict, pairs, short: dict) -> str:
    """Markdown table of num/den for each (num, den) pair present: the ratio of the
    medians, the median of the paired (same-round) ratios and, as a cross-check, the
    ratio of the minima (interference only adds time, so the fastest run is the least
    disturbed)."""
    rows = []
    for num, den in pairs:
        if num not in results or den not in results:
            continue
        low = {v: min(x["loop"] for x in results[v]) for v in (num, den)}
        rows.append(
            {
                "ratio": f"({short[num]})/({short[den]})",
                "of medians": f"{median(results, num) / median(results, den):.4f}",
                "median of paired": f"{paired(results, num, den):.4f}",
                "of minima": f"{low[num] / low[den]:.4f}",
            }
        )
    return markdown(rows)


def variant_table(results: dict, labels: dict, keys: dict, caption: str = "") -> str:
    """Markdown table, a row a variant: loop-time median, min, max, then the median of
    each result key in `keys` ({key: (column title, format)}); `caption` above it."""
    rows = []
    for v, label in labels.items():
        if v not in results:
            continue
        loops = [x["loop"] for x in results[v]]
        row = {
            "variant": label,
            "median": f"{median(results, v):.3f}",
            "min": f"{min(loops):.3f}",
            "max": f"{max(loops):.3f}",
        }
        for key, (title, fmt) in keys.items():
            row[title] = format(median(results, v, key), fmt)
        rows.append(row)
    return (caption + "\n\n" if caption else "") + markdown(rows)


def contention_warning(results: dict) -> bool:
    """Print the warning when other processes were busy; True if they were."""
    b = busiest(results)
    if b > CONTENTION:
        print(
            f"WARNING: other processes kept up to {b:.2f} cores busy during the timed runs; "
            "loop times on a shared machine vary with that (and with load this script cannot "
            "see, e.g. on a VM's host), so the ratios are unreliable: re-run on a quiet machine"
        )
        return True
    return False


def target_line(what: str, ratio: float, target: float, paired_ratio: float, results: dict) -> None:
    """Print whether ratio <= target (marked unreliable when the machine was busy)."""
    verdict = "MET" if ratio <= target else "NOT MET"
    if busiest(results) > CONTENTION:
        verdict += " (unreliable: the machine was busy, see the warning)"
    print(
        f"target {what} <= {target:.2f}: {verdict}; {ratio:.4f} from the medians, "
        f"{paired_ratio:.4f} paired"
    )


def finish(results: dict, outdir) -> int:
    """The contention warning and where the logs are; the exit status (0: a measurement,
    not a test)."""
    contention_warning(results)
    print(f"logs in {outdir}")
    return 0


def print_summary_head(version: str, args, runs_line: str) -> None:
    """The lines above a benchmark's tables: LIGGGHTS version, machine, what was run."""
    print()
    print(f"LIGGGHTS: {version}")
    print(f"machine:  nproc {nproc()}, CPU {cpu_model()}, load avg {loadavg()} (at end)")
    print(
        f"runs:     {args.steps} steps each, {args.repeats} repeats (+{args.warmup} warm-up), "
        f"{runs_line}"
    )
