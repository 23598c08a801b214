#!/usr/bin/env python3
"""Per-step cost of the package's styles as instruction counts (valgrind callgrind).

Wall-clock ratios on a shared machine move by several per cent with the load;
instruction counts do not. For each benchmark deck and variant this runs 0 and
N steps from the cached bed under callgrind, takes (total(N) - total(0)) / N as
the cost of a step, and prints each variant's ratio to the deck's baseline.

    .venv/bin/python benchmarks/bench_instructions.py [--steps 200] [--exe build/liggghts-intruder]

Needs the beds the wall-clock benchmarks cache in benchmarks/out/
(bench_virtual_spring.py: bench_bed.restart; bench_force_chains.py:
chains_bed_30x30/packing.restart). Takes a few minutes (valgrind runs ~50x slower).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
from pathlib import Path

from intruder.paths import find_driver, find_inputs

HERE = Path(__file__).resolve().parent

# deck, variables, baseline variant, (variant, what it measures, target ratio or None)
CASES = [
    (
        "in.bench_drag",
        {"restart": "{out}/bench_bed.restart", "K": "1000", "V": "0.5", "thermo": "1000"},
        "none",
        [
            ("still", "fix virtual/spring, not moving (its own cost)", 1.02),
            ("ours", "fix virtual/spring, dragging", None),
            ("stock", "fix addforce + equal-style variable", None),
        ],
    ),
    (
        "in.bench_work",
        {"restart": "{out}/bench_bed.restart", "K": "1000", "V": "0.5", "thermo": "1000"},
        "spring",
        [
            ("work1000", "compute intruder/work, vector every 1000 steps", None),
            ("work1", "compute intruder/work, vector every step", 1.03),
            ("audit1000", "compute intruder/work audit yes, every 1000 steps", None),
            ("audit1", "compute intruder/work audit yes, every step", 1.60),
        ],
    ),
    (
        "in.bench_chains",
        {
            "packing": "{out}/chains_bed_30x30/packing.restart",
            "inputs": "{inputs}",
            "chainsfile": "{tmp}/chains.txt",
        },
        "none",
        [("chains", "compute force/chains every 100 steps (30 482 grains)", 1.05)],
    ),
    # the drag deck's sampling (sample_dt / dt = 25 steps per evaluation) on the 27 545-grain
    # tiling of benchmarks/bench_force_chains.py --mode scaling, both sources of the contacts
    (
        "in.bench_chains",
        {
            "packing": "{out}/chains_tile_20x20.restart",
            "inputs": "{inputs}",
            "n_cells_x": "20",
            "n_cells_y": "20",
            "chainsfile": "{tmp}/chains.txt",
        },
        "none",
        [
            (
                "chains25",
                "compute force/chains every 25 steps, contacts recompute (27 545 grains)",
                1.10,
            ),
            (
                "chains25store",
                "compute force/chains every 25 steps, contacts store (27 545 grains)",
                None,
            ),
        ],
    ),
]


def instructions(exe: Path, deck: Path, variables: dict, tmp: Path, tag: str) -> int:
    out = tmp / f"cg.{tag}"
    cmd = [
        "valgrind",
        "--tool=callgrind",
        f"--callgrind-out-file={out}",
        str(exe),
        "-in",
        str(deck),
        "-log",
        str(tmp / f"{tag}.log"),
        "-screen",
        str(tmp / f"{tag}.screen"),
    ]
    for k, v in variables.items():
        cmd += ["-var", k, v]
    r = subprocess.run(cmd, capture_output=True, text=True)
    m = re.search(r"I\s+refs:\s+([\d,]+)", r.stderr)
    if r.returncode != 0 or not m:
        raise SystemExit(
            f"{tag}: valgrind/LIGGGHTS failed (see {tmp / (tag + '.log')})\n{r.stderr[-1000:]}"
        )
    return int(m.group(1).replace(",", ""))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--exe", type=Path, default=None, help="the driver (default: as intruder.paths.find_driver)"
    )
    p.add_argument("--outdir", type=Path, default=HERE / "out")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument(
        "--only",
        default=None,
        help="only the variants whose name starts with this (e.g. chains25), with their baseline",
    )
    a = p.parse_args()
    a.exe = find_driver(a.exe)
    inputs = find_inputs(driver=a.exe)
    tmp = Path(tempfile.mkdtemp(prefix="bench-instructions-"))
    print(f"# instructions per step, {a.steps} steps, {a.exe}")
    print(f"{'variant':58s} {'per step':>12s} {'ratio':>8s}  target")
    for deck, variables, base, variants in CASES:
        if a.only:
            variants = [x for x in variants if x[0].startswith(a.only)]
            if not variants:
                continue
        var = {k: v.format(out=a.outdir, tmp=tmp, inputs=inputs) for k, v in variables.items()}
        start = instructions(
            a.exe, HERE / deck, {**var, "variant": base, "nsteps": "0"}, tmp, f"{deck}.0"
        )

        def per_step(v):
            return (
                instructions(
                    a.exe,
                    HERE / deck,
                    {**var, "variant": v, "nsteps": str(a.steps)},
                    tmp,
                    f"{deck}.{v}",
                )
                - start
            ) / a.steps

        b = per_step(base)
        print(f"{deck + ': ' + base + ' (baseline)':58s} {b / 1e6:10.3f} M {1.0:8.4f}")
        for v, what, target in variants:
            c = per_step(v)
            verdict = (
                ""
                if target is None
                else (f"<= {target}: " + ("met" if c / b <= target else "NOT met"))
            )
            print(f"  {what:56s} {c / 1e6:10.3f} M {c / b:8.4f}  {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
