"""Figures and the claims table of a study.

    intruder-report --study runs/ci --out docs/study/ci
        [--calibration runs/calibration/drag]

Writes fig6_cases, fig7_froude_solid_fraction, fig8_maxima, fig9_work (PNG and
PDF), fig3_calibration (with --calibration), measures.csv (one row per drag),
aggregate.csv (mean, sd and n over packings per case) and claims.md.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import pandas as pd

from . import analysis, claims, figures
from .. import plotstyle, runs

REPRESENTATIVE = [(1000, 0.25), (100000, 0.25), (1000, 32)]  # the paper's Fig. 6 cases


def main(argv=None) -> int:
    try:
        return _main(argv)
    except runs.RunFileError as e:
        print(f"intruder.paper.report: {e}", file=sys.stderr)
        return 2


def _main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--study", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--calibration", type=Path, help="folder of a calibration drag (series.csv)")
    a = p.parse_args(argv)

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
    if not a.study.is_dir():
        raise runs.RunFileError(f"--study {a.study}: no such study folder")
    measures = analysis.study_measures(a.study)
    if measures.empty:
        raise SystemExit(f"{a.study}: no finished drag")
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

    present = [(k, v) for k, v in REPRESENTATIVE if ((measures["K"] == k) & (measures["V"] == v)).any()]
    if not present:  # a reduced study: its extreme cases instead
        ks, vs = sorted(measures["K"].unique()), sorted(measures["V"].unique())
        present = list(dict.fromkeys([(ks[0], vs[0]), (ks[-1], vs[0]), (ks[0], vs[-1])]))
    fig, axes = plt.subplots(3, len(present), figsize=(plotstyle.DOUBLE, 6.5), squeeze=False,
                             layout="constrained")
    for col, (k, v) in enumerate(present):
        series = runs.read_series(a.study / runs.case_folder(k, v) / runs.packing_folder(0) / "series.csv")
        figures.fig6_case(axes[:, col], series, f"{v:g} m/s, {k / 1000:g} kN/m")
    plotstyle.panel_letters(axes.T)  # down each case's column: (a)-(c) the first case
    plotstyle.save(fig, a.out / "fig6_cases")
    plt.close(fig)

    if a.calibration:
        fig, axes = plt.subplots(2, 1, figsize=plotstyle.size("single", 1.05), sharex=True,
                                 layout="constrained")
        figures.fig3_trace(axes, pd.read_csv(a.calibration / "series.csv"))
        plotstyle.panel_letters(axes)
        plotstyle.save(fig, a.out / "fig3_calibration")
        plt.close(fig)

    table = claims.check_all(agg)
    (a.out / "claims.md").write_text(
        f"# Claims of the paper against the study `{a.study}`\n\n"
        f"{len(measures)} drags, {agg['n'].max()} packing(s) per case. Values: mean ± sd over packings.\n"
        "Definitions: docs/study.md.\n\n" + claims.to_markdown(table))
    print(f"wrote {a.out}: {len(measures)} drags, {len(table)} claims")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
