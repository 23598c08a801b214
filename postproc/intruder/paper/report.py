"""Figures and the claims table of a study.

    intruder-report --study runs/ci --out docs/study/ci
        [--calibration runs/calibration/drag]
    /usr/bin/python3 -m intruder.paper.report --archive docs/study/laptop --out docs/study/laptop
        (re-analyse the committed compact results, no run folder needed)

Writes fig6_cases, fig7_froude_solid_fraction, fig8_maxima, fig9_work (PNG and
PDF), fig3_calibration (with --calibration), measures.csv (one row per drag),
aggregate.csv (mean, sd and n over packings per case) and claims.md.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from . import analysis, claims, figures
from .. import plotstyle, runs
from ..study import archive as compact

REPRESENTATIVE = [(1000, 0.25), (100000, 0.25), (1000, 32)]  # the paper's Fig. 6 cases


def main(argv=None) -> int:
    try:
        return _main(argv)
    except runs.WriteError as e:  # a figure or table that cannot be written (a full disk)
        print(f"intruder.paper.report: {e}", file=sys.stderr)
        return 1
    except runs.RunFileError as e:
        print(f"intruder.paper.report: {e}", file=sys.stderr)
        return 2


def per_case(n) -> str:
    """'4 packings' or '3-4 packings' from the per-case packing counts."""
    lo, hi = int(n.min()), int(n.max())
    return f"{lo} packing{'s' if lo != 1 else ''}" if lo == hi else f"{lo}-{hi} packings"


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--study", type=Path, help="a study folder (run folders with series.csv)")
    src.add_argument("--archive", type=Path, help="a study's compact results (intruder.study.archive)")
    p.add_argument("--prefix", default="", help="with --archive: only runs whose key starts so")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--calibration", type=Path, help="folder of a calibration drag (series.csv)")
    a = p.parse_args(argv)
    try:
        return _report(a)
    except OSError as e:
        raise runs.write_error(e, e.filename or f"{a.out}/ (a figure or table)") from None


def _report(a) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plotstyle.use_style()

    try:
        a.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise runs.RunFileError(f"--out {a.out}: cannot be made a folder ({e.strerror})") from None
    if not os.access(a.out, os.W_OK):
        raise runs.RunFileError(f"--out {a.out}: not writable")
    if a.study and not a.study.is_dir():
        raise runs.RunFileError(f"--study {a.study}: no such study folder")
    if a.archive and not a.archive.is_dir():
        raise runs.RunFileError(f"--archive {a.archive}: no such folder of compact results")
    if a.calibration and not (a.calibration / "series.csv").is_file():
        raise runs.RunFileError(f"--calibration {a.calibration}: no series.csv there (the folder of a "
                                "calibration drag)")
    source = a.study or a.archive
    note = lambda text: print(f"intruder.paper.report: {text}", file=sys.stderr)  # noqa: E731
    measures = analysis.study_measures(a.study, note) if a.study else compact.study_measures(a.archive, a.prefix)
    if measures.empty:
        raise runs.RunFileError(f"{source}: no finished drag")
    if a.archive:  # the archive's extra columns are not measures to average
        measures = measures.drop(columns=[c for c in measures.columns
                                          if c.startswith("x_") or c in ("key", "ranks", "core_h")])
    agg = analysis.aggregate(measures)
    measures.to_csv(a.out / "measures.csv", index=False)
    agg.to_csv(a.out / "aggregate.csv", index=False)

    for name, draw in (("fig7_froude_solid_fraction", figures.fig7), ("fig8_maxima", figures.fig8),
                       ("fig9_work", figures.fig9)):
        fig, axes = plt.subplots(1, 2, figsize=plotstyle.size("double", 0.4), layout="constrained")
        draw(axes, agg)
        plotstyle.panel_letters(axes)
        plotstyle.save(fig, a.out / name)
        plt.close(fig)

    # Fig. 6: representative cases of packing 0 (only drags the study verified)
    first = measures[measures["packing"] == runs.packing_folder(0)]
    present = [(k, v) for k, v in REPRESENTATIVE if ((first["K"] == k) & (first["V"] == v)).any()]
    if not present and not first.empty:  # a reduced study: its extreme cases instead
        ks, vs = sorted(first["K"].unique()), sorted(first["V"].unique())
        present = [(k, v) for k, v in dict.fromkeys([(ks[0], vs[0]), (ks[-1], vs[0]), (ks[0], vs[-1])])
                   if ((first["K"] == k) & (first["V"] == v)).any()]
    if present:
        fig = plt.figure(figsize=(plotstyle.DOUBLE, 6.8), layout="constrained")
        panels, strip = fig.subfigures(2, 1, height_ratios=[1, 0.07])
        columns = panels.subfigures(1, len(present), squeeze=False)[0]
        axes = np.array([col.subplots(3, 1) for col in columns]).T  # axes[row, case]
        for col, (k, v) in enumerate(present):
            key = f"{a.prefix}{runs.case_folder(k, v)}/{runs.packing_folder(0)}"
            series = (runs.read_series(a.study / key / "series.csv") if a.study
                      else compact.load(a.archive, key)["series"])
            figures.fig6_case(axes[:, col], series)
            columns[col].suptitle(f"{v:g} m/s, {k / 1000:g} kN/m (packing 0)", fontsize=plotstyle.FONT_PT)
        figures.fig6_legend(strip, axes)
        plotstyle.panel_letters(axes.T)  # down each case's column: (a)-(c) the first case
        plotstyle.save(fig, a.out / "fig6_cases")
        plt.close(fig)
    else:
        note("no drag of packing p00 finished: fig6_cases (packing 0) is not drawn")

    calibration = runs.read_series(a.calibration / "series.csv") if a.calibration else None
    if calibration is not None:
        fig, axes = plt.subplots(2, 1, figsize=plotstyle.size("single", 1.05), sharex=True,
                                 layout="constrained")
        figures.fig3_trace(axes, calibration)
        plotstyle.panel_letters(axes)
        plotstyle.save(fig, a.out / "fig3_calibration")
        plt.close(fig)

    table = claims.check_all(agg, calibration)
    (a.out / "claims.md").write_text(
        f"# Claims of the paper against the study `{source.name}{'/' + a.prefix if a.prefix else ''}`\n\n"
        f"{len(measures)} drags, {per_case(agg['n'])} per case. Values: mean ± sd over packings.\n"
        "Definitions: docs/study.md; rules and the spread column: intruder/paper/claims.py.\n\n"
        + claims.summary(table) + "\n\n" + claims.to_markdown(table))
    print(f"wrote {a.out}: {len(measures)} drags, {len(table)} claims")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
