#!/usr/bin/env python3
"""Golden-reference tests of the styles' global vectors (as LAMMPS' unittest/force-styles).

Each style has a short fixed deck, tests/golden/STYLE.in (the lattice bed of bed.in, then
the style through a 0.03 s drag, one MPI rank), and a reference file STYLE.golden: the
global vector after the run, with the tolerance it is compared at. A refactor that keeps
the physics keeps these numbers; one that changes them fails here and says which element
moved by how much.

    golden.py --driver build/liggghts-intruder                 # check every style
    golden.py --driver build/liggghts-intruder fix_virtual_spring
    golden.py --driver build/liggghts-intruder --regenerate    # rewrite the .golden files

Regenerate only for an intended change of the numbers, and say why in the commit.
Tolerance: |new - ref| <= epsilon * max(|ref|, floor) per element, epsilon = 1e-5. The
bed is a granular packing, so a perturbation grows during the run: changing the timestep
by 5e-14 (relative) moves the vectors by up to 6.4e-7 (relative; measured), 15 times inside
epsilon, which is the size of change an operation-order refactor makes (round-off, 1e-16 a
step); changing it by 5e-9 moves them by 7e-3 (measured), 700 times outside, and a changed
formula or model by more. The force-chain compute is compared on its counts only (exactly):
those are defined by the walk of Section 3 and will not change, whereas its forces follow
the contact model.

Standard library only: CTest runs it with /usr/bin/python3 (label `golden`).
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

# style: (elements compared, 1-based; None = all), epsilon, floor
STYLES = {
    "fix_virtual_spring": (None, 1e-5, 1e-12),
    "compute_intruder_work": (None, 1e-5, 1e-12),
    "compute_intruder_window": (None, 1e-5, 1e-12),
    "compute_force_chains": ([1, 2, 3, 7, 8, 9], 0.0, 0.0),
}


def run_deck(driver: str, style: str) -> tuple[dict[int, float], str]:
    """Run STYLE.in; return {index: value} of its GOLDEN lines and the LIGGGHTS version line."""
    with tempfile.TemporaryDirectory(prefix=f"golden-{style}-") as tmp:
        log, screen = Path(tmp) / "log.liggghts", Path(tmp) / "screen.txt"
        proc = subprocess.run([driver, "-in", str(HERE / f"{style}.in"), "-var", "golden", str(HERE),
                               "-log", str(log), "-screen", str(screen)], cwd=tmp,
                              capture_output=True, text=True)
        text = log.read_text(errors="replace") if log.exists() else ""
        if proc.returncode != 0 or "ERROR" in text:
            errors = [line for line in (text + screen.read_text(errors="replace")).splitlines()
                      if "ERROR" in line] if screen.exists() else []
            raise SystemExit(f"{style}.in failed (exit {proc.returncode}): {errors[:1] or proc.stderr[-500:]}")
    values = {int(i): float(v) for i, v in re.findall(r"^GOLDEN (\d+) (\S+)$", text, re.M)}
    if not values:
        raise SystemExit(f"{style}.in printed no GOLDEN line")
    version = next((line for line in text.splitlines() if line.startswith("LIGGGHTS")), "LIGGGHTS ?")
    return values, version


def read_golden(style: str) -> tuple[dict, dict[int, float]]:
    header, values = {}, {}
    for line in (HERE / f"{style}.golden").read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        key, value = line.split(None, 1)
        if key.isdigit():
            values[int(key)] = float(value)
        else:
            header[key] = value.strip()
    return header, values


def write_golden(style: str, values: dict[int, float], version: str) -> None:
    compared, epsilon, floor = STYLES[style]
    lines = [f"# Golden reference of {style}: the global vector after tests/golden/{style}.in",
             "# (one MPI rank). Regenerate: /usr/bin/python3 tests/golden/golden.py --regenerate",
             "#   --driver build/liggghts-intruder   (only for an intended change; say why).",
             "# Compared per element: |new - ref| <= epsilon * max(|ref|, floor).",
             f"# Made with: {version.strip()}",
             f"style {style}", f"epsilon {epsilon:g}", f"floor {floor:g}",
             "compared " + ("all" if compared is None else " ".join(map(str, compared)))]
    lines += [f"{i} {values[i]!r}" for i in sorted(values)]
    (HERE / f"{style}.golden").write_text("\n".join(lines) + "\n")


def check(style: str, values: dict[int, float]) -> list[str]:
    header, ref = read_golden(style)
    epsilon, floor = float(header["epsilon"]), float(header["floor"])
    compared = sorted(ref) if header["compared"] == "all" else [int(i) for i in header["compared"].split()]
    if sorted(values) != sorted(ref):
        return [f"{style}: the vector has elements {sorted(values)}, the reference {sorted(ref)}"]
    failures = []
    for i in compared:
        tol = epsilon * max(abs(ref[i]), floor)
        if not abs(values[i] - ref[i]) <= tol:
            rel = abs(values[i] - ref[i]) / abs(ref[i]) if ref[i] else float("inf")
            failures.append(f"{style}[{i}] = {values[i]!r}, reference {ref[i]!r} "
                            f"(|diff| {abs(values[i] - ref[i]):.3g}, relative {rel:.3g}; tolerance {tol:.3g})")
    return failures


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("styles", nargs="*", help=f"styles (default all: {', '.join(STYLES)})")
    p.add_argument("--driver", required=True, help="the liggghts-intruder executable")
    p.add_argument("--regenerate", action="store_true", help="rewrite the .golden files")
    a = p.parse_args(argv)
    a.driver = str(Path(a.driver).resolve())  # the decks run in a temporary folder
    unknown = [s for s in a.styles if s not in STYLES]
    if unknown:
        p.error(f"unknown style(s) {', '.join(unknown)}; known: {', '.join(STYLES)}")
    failures = []
    for style in a.styles or STYLES:
        values, version = run_deck(a.driver, style)
        if a.regenerate:
            write_golden(style, values, version)
            print(f"{style}: wrote {style}.golden ({len(values)} elements)")
            continue
        bad = check(style, values)
        failures += bad
        compared = STYLES[style][0] or sorted(values)
        print(f"{style}: {'FAILED' if bad else 'ok'} ({len(compared)} elements compared)")
    for f in failures:
        print(f, file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
