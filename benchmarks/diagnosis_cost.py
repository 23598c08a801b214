#!/usr/bin/env python3
"""What a diagnosis costs: a prepared set-up once, then a recording cold and warm.

    .venv/bin/python benchmarks/diagnosis_cost.py --prepared runs/cache-full --recording REC.csv
        [--setup calibration] [--set wire_guide=0] [--jobs 2] [--work DIR] [--out results/diagnosis/cost.md]

The prepared set-up (``intruder-diagnose prepare``): its runs and the sum of their measured run
times (each run's own wall time, one rank: the core time it took). Then ``intruder-diagnose``
on the recording with ``--prepared`` and an empty cache of its own (cold: the runs that are the
recording's own, the claim gate's reruns and any packings added while a call is borderline),
and again with that cache filled (warm): wall time, the CPU time of the diagnosis and its
LIGGGHTS children, the LIGGGHTS runs it started, and the load average of the machine (its other
work shares the cores).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

from intruder.tables import markdown


def prepared_runs(prepared: Path) -> tuple[int, float]:
    """The finished runs under a prepared cache and the sum of their measured run times [s]."""
    n, total = 0, 0.0
    for m in prepared.glob("*/**/meta.json"):
        try:
            meta = json.loads(m.read_text())
        except (ValueError, OSError):
            continue
        if meta.get("status") == "ok" and "wall_time_s" in meta:
            n += 1
            total += float(meta["wall_time_s"]) * int(meta.get("ranks", 1))
    return n, total


def timed(args: list[str], log: Path) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    with open(log, "w") as f:
        rc = subprocess.run(args, stdout=f, stderr=subprocess.STDOUT).returncode
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"rc": rc, "wall_s": wall, "cpu_s": cpu, "load": (load0 + os.getloadavg()[0]) / 2}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--prepared", type=Path, required=True)
    p.add_argument("--recording", type=Path, required=True)
    p.add_argument("--setup", default="calibration")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--work", type=Path, default=Path("runs/diagnosis-cost"))
    p.add_argument("--out", type=Path)
    p.add_argument("--diagnose-arg", action="append", default=[], metavar="ARG")
    a = p.parse_args(argv)
    sets = a.set or ["wire_guide=0"]
    shutil.rmtree(a.work, ignore_errors=True)
    a.work.mkdir(parents=True)
    n, core = prepared_runs(a.prepared)
    base = [
        sys.executable,
        "-m",
        "intruder.diagnosis",
        str(a.recording),
        "--setup",
        a.setup,
        *[x for kv in sets for x in ("--set", kv)],
        "--jobs",
        str(a.jobs),
        "--prepared",
        str(a.prepared),
        "--cache",
        str(a.work / "cache"),
        *a.diagnose_arg,
    ]
    rows = []
    for name in ("cold", "warm"):
        r = timed(base + ["--out", str(a.work / name)], a.work / f"{name}.log")
        d = json.loads((a.work / name / "diagnosis.json").read_text()) if r["rc"] == 0 else {}
        rows.append(
            [
                name,
                f"{r['wall_s']:.0f} s ({r['wall_s'] / 60:.1f} min)",
                f"{r['cpu_s']:.0f} s",
                str(d.get("simulations_run", "")),
                f"{r['load']:.1f}",
                d.get("diagnosis", f"exit {r['rc']}"),
            ]
        )
        print(f"diagnosis_cost: {name}: {rows[-1]}", flush=True)
    command = " ".join(
        [
            "benchmarks/diagnosis_cost.py",
            "--prepared",
            str(a.prepared),
            "--recording",
            str(a.recording),
            "--setup",
            a.setup,
            *[x for kv in sets for x in ("--set", kv)],
            "--jobs",
            str(a.jobs),
            "--work",
            str(a.work),
        ]
        + (["--out", str(a.out)] if a.out else [])
        + [f"--diagnose-arg={x}" for x in a.diagnose_arg]
    )
    text = "\n".join(
        [
            "# The cost of a diagnosis",
            "",
            "Regenerate with:",
            "",
            "```sh",
            command,
            "```",
            "",
            f"The prepared set-up `{a.prepared}` ({a.setup} {' '.join(sets)}): {n} runs, {core / 60:.0f} core-min of "
            f"LIGGGHTS (each run's own wall time, one rank; on 2 cores about {core / 120:.0f} min), made once by "
            f"`intruder-diagnose prepare` and read by every diagnosis of the set-up.",
            "",
            f"The recording `{a.recording}`, diagnosed with `--jobs {a.jobs}` against it, first with an empty cache of "
            f"its own (cold), then again (warm). CPU: the diagnosis and its LIGGGHTS runs; load: the machine's "
            f"1-minute load average, its other work included.",
            "",
            *markdown(
                rows,
                columns=["diagnosis", "wall time", "CPU", "LIGGGHTS runs", "load", "diagnosed"],
            ).splitlines(),
        ]
    )
    print(text)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
